"""``GET /health``: the database and the broker, never a connection string."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy import text

from app.api.deps import SettingsDep
from app.core.db import backend_name, session_scope
from app.core.queue import celery_for
from app.models import ComponentHealth, HealthPublic

router = APIRouter(tags=["utils"])


def _database(settings) -> ComponentHealth:
    try:
        with session_scope(settings) as session:
            session.execute(text("SELECT 1"))
        return ComponentHealth(ok=True, backend=backend_name(settings))
    except Exception as exc:  # report the kind of failure only: messages can carry hosts and user names
        return ComponentHealth(ok=False, backend=backend_name(settings), error=type(exc).__name__)


def _broker(settings) -> ComponentHealth:
    try:
        with celery_for(settings).connection_for_read() as connection:
            connection.ensure_connection(max_retries=0, timeout=2)
        return ComponentHealth(ok=True, backend="redis")
    except Exception as exc:
        return ComponentHealth(ok=False, backend="redis", error=type(exc).__name__)


@router.get("/health", response_model=HealthPublic, responses={503: {"model": HealthPublic}})
def health(settings: SettingsDep) -> JSONResponse:
    report = HealthPublic(status="ok", database=_database(settings), broker=_broker(settings),
                          access_control=bool(settings.tokens))
    if not (report.database.ok and report.broker.ok):
        report.status = "degraded"
    return JSONResponse(report.model_dump(), status_code=200 if report.status == "ok" else 503)
