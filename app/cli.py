"""``ttbi api [--host H] [--port P]``: the API under uvicorn, bound to 127.0.0.1 unless told otherwise."""

from __future__ import annotations

import logging

import uvicorn

from app.core.config import get_settings


def run_api(host: str | None = None, port: int | None = None) -> None:
    settings = get_settings()
    host = host or settings.api_host
    if host not in ("127.0.0.1", "localhost", "::1") and not settings.tokens:
        logging.getLogger("ttbi.api").warning("binding %s without TTBI_API_TOKENS: anyone on the network can use "
                                              "the API", host)
    uvicorn.run("app.main:app", host=host, port=port or settings.api_port, log_level="info")
