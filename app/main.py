"""The FastAPI app: ``uvicorn app.main:app`` (or ``ttbi api``)."""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

import anyio
import swagger_ui_bundle
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import DBAPIError
from sqlalchemy.exc import TimeoutError as SQLAlchemyTimeoutError
from starlette.middleware.trustedhost import TrustedHostMiddleware

import solver
from app.api.main import api_router
from app.core import db
from app.core.config import get_settings
from app.models import AxlesFromCsv, JobCreate
from app.service.errors import Refused
from app.service.reaper import Reaper
from solver.case import json_path

log = logging.getLogger("ttbi.api")
#: Where Swagger UI's own files are served (from the swagger-ui-bundle package).
DOCS = "/docs/assets"


class BodyLimit:
    """ASGI middleware: a request body over ``limit`` bytes gets 413 before any route reads it
    (by its Content-Length, or by counting a chunked body)."""

    def __init__(self, app, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.limit:
            return await self._refuse(send)
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                break
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            more = message.get("more_body", False)
            if size > self.limit:
                return await self._refuse(send)
        body, replayed = b"".join(chunks), False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, send):
        response = JSONResponse({"detail": f"Request body too large: at most {self.limit} bytes"}, status_code=413)
        await response({"type": "http"}, None, send)


#: On every response that does not set its own (the dashboard does): no sniffing, no framing, no referrer.
SECURITY_HEADERS = ((b"x-content-type-options", b"nosniff"), (b"x-frame-options", b"DENY"),
                    (b"referrer-policy", b"no-referrer"), (b"content-security-policy", b"frame-ancestors 'none'"))


class SecurityHeaders:
    """ASGI middleware: :data:`SECURITY_HEADERS` on every HTTP response (JSON, CSV, PNG, SVG, the docs)."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def with_headers(message):
            if message["type"] == "http.response.start":
                present = {name.lower() for name, _ in message.get("headers", [])}
                message["headers"] = [*message.get("headers", []),
                                      *((n, v) for n, v in SECURITY_HEADERS if n not in present)]
            await send(message)

        await self.app(scope, receive, with_headers)


def _case_error(_request: Request, exc: solver.CaseError) -> JSONResponse:
    n = len(exc.errors)
    detail = "The request is not valid: " + "; ".join(f"{e['path']}: {e['msg']}" for e in exc.errors)
    return JSONResponse({"detail": detail if n else "The request is not valid", "errors": exc.errors},
                        status_code=422)


def _refused(_request: Request, exc: Refused) -> JSONResponse:
    return JSONResponse({"detail": exc.detail}, status_code=exc.status)


def _store_busy(_request: Request, exc: DBAPIError | SQLAlchemyTimeoutError) -> JSONResponse:
    """The store is busy (no pooled connection within TTBI_DB_POOL_TIMEOUT, or SQLite still locked after its
    busy timeout): 503, to be tried again; any other database error is the server's (500)."""
    if isinstance(exc, DBAPIError) and not db.is_busy(exc):
        raise exc
    log.warning("store busy: %s", type(exc).__name__)
    return JSONResponse({"detail": "The store is busy: try again in a few seconds"}, status_code=503,
                        headers={"Retry-After": "2"})


def _out_of_range(request: Request, exc: ArithmeticError | RecursionError | UnicodeError) -> JSONResponse:
    """Input that the parsers let through but arithmetic or encoding cannot take (a number beyond what a
    computation or the store holds, structures nested too deep, text that is not Unicode): 422, not 500."""
    log.warning("input out of range on %s %s: %s", request.method, request.url.path, type(exc).__name__)
    return JSONResponse({"detail": f"The request has a value out of range ({type(exc).__name__}): check its "
                                   f"numbers and text"}, status_code=422)


def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = [{"loc": list(e["loc"]), "path": json_path(tuple(e["loc"])), "msg": e["msg"]} for e in exc.errors()]
    return _case_error(request, solver.CaseError(errors))


def _openapi(app: FastAPI) -> dict:
    """The generated schema, with the case (the solver's model), the job request and a CSV train as request bodies."""
    if app.openapi_schema is None:
        schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in (solver.Case, JobCreate, AxlesFromCsv):
            model_schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
            components.update(model_schema.pop("$defs", {}))
            components[model.__name__] = model_schema
        schema["components"]["securitySchemes"] = {"bearer": {
            "type": "http", "scheme": "bearer",
            "description": "A token of TTBI_API_TOKENS (no token when the API is open)"}}
        schema["security"] = [{"bearer": []}, {}]
        app.openapi_schema = schema
    return app.openapi_schema


def _docs() -> HTMLResponse:
    """Swagger UI with its assets served from the app (under :data:`DOCS`): it works offline."""
    return get_swagger_ui_html(openapi_url="/openapi.json", title="ttbi API",
                               swagger_js_url=f"{DOCS}/swagger-ui-bundle.js", swagger_css_url=f"{DOCS}/swagger-ui.css",
                               swagger_favicon_url=f"{DOCS}/favicon-32x32.png")


@asynccontextmanager
async def lifespan(app: FastAPI):
    settings = get_settings()
    anyio.to_thread.current_default_thread_limiter().total_tokens = settings.api_threads
    db.create_schema(settings)
    if settings.tokens:
        log.info("access control on: %d bearer token(s) accepted", len(settings.tokens))
    else:
        log.warning("TTBI_API_TOKENS is not set: the API is open to anyone who can reach it")
    Reaper.start_once(settings, name="api")
    yield
    Reaper.stop_all()


def create_app() -> FastAPI:
    settings = get_settings()
    app = FastAPI(title="Train–track–bridge dynamics service", version="1",
                  description="Speed sweeps of the train–track–bridge solver (Lou, Yu & Zeng 2007) on workers; "
                              "results as JSON, CSV and plots. SI units throughout.",
                  lifespan=lifespan, docs_url=None, redoc_url=None)
    app.mount(DOCS, StaticFiles(directory=swagger_ui_bundle.swagger_ui_path), name="docs-assets")
    app.add_api_route("/docs", _docs, include_in_schema=False)
    app.include_router(api_router)
    app.add_exception_handler(solver.CaseError, _case_error)
    app.add_exception_handler(Refused, _refused)
    app.add_exception_handler(RequestValidationError, _validation_error)
    for error in (ArithmeticError, RecursionError, UnicodeError):
        app.add_exception_handler(error, _out_of_range)
    app.add_exception_handler(SQLAlchemyTimeoutError, _store_busy)
    app.add_exception_handler(DBAPIError, _store_busy)
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=settings.hosts)
    app.add_middleware(SecurityHeaders)
    app.openapi = lambda: _openapi(app)
    return app


app = create_app()
