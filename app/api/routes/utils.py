"""``GET /health``: the database and the broker, never a connection string.

It answers while every thread of the API is busy: it is a coroutine, its checks run on threads of their own
(:data:`CHECKS`), and the database is probed on a connection of its own with a short timeout
(:func:`app.core.db.probe`), not one of the pool.
"""

from __future__ import annotations

import anyio
from fastapi import APIRouter
from fastapi.responses import JSONResponse

from app.core.config import Settings, get_settings
from app.core.db import backend_name, probe
from app.core.queue import celery_for
from app.models import ComponentHealth, HealthPublic

router = APIRouter(tags=["utils"])

#: Threads of the health checks, apart from the routes' threads.
CHECKS = anyio.CapacityLimiter(4)


def _database(settings: Settings) -> ComponentHealth:
    try:
        probe(settings, timeout=2.0)
        return ComponentHealth(ok=True, backend=backend_name(settings))
    except Exception as exc:  # report the kind of failure only: messages can carry hosts and user names
        return ComponentHealth(ok=False, backend=backend_name(settings), error=type(exc).__name__)


def _broker(settings: Settings) -> ComponentHealth:
    try:
        with celery_for(settings).connection_for_read() as connection:
            connection.ensure_connection(max_retries=0, timeout=2)
        return ComponentHealth(ok=True, backend="redis")
    except Exception as exc:
        return ComponentHealth(ok=False, backend="redis", error=type(exc).__name__)


@router.get("/health", response_model=HealthPublic, responses={503: {"model": HealthPublic}})
async def health() -> JSONResponse:
    settings = get_settings()
    database = await anyio.to_thread.run_sync(_database, settings, limiter=CHECKS)
    broker = await anyio.to_thread.run_sync(_broker, settings, limiter=CHECKS)
    report = HealthPublic(status="ok", database=database, broker=broker, access_control=bool(settings.tokens))
    if not (report.database.ok and report.broker.ok):
        report.status = "degraded"
    return JSONResponse(report.model_dump(), status_code=200 if report.status == "ok" else 503)
