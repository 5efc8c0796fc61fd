"""``ttbi api [--host H] [--port P]``: the API under uvicorn, bound to 127.0.0.1 unless told otherwise."""

from __future__ import annotations

import copy
import logging

import uvicorn
from uvicorn.config import LOGGING_CONFIG

from app.core.config import get_settings


def run_api(host: str | None = None, port: int | None = None) -> None:
    settings = get_settings()
    host = host or settings.api_host
    if host not in ("127.0.0.1", "localhost", "::1") and not settings.tokens:
        logging.getLogger("ttbi.api").warning("binding %s without TTBI_API_TOKENS: anyone on the network can use "
                                              "the API", host)
    uvicorn.run("app.main:app", host=host, port=port or settings.api_port, log_level="info", log_config=log_config())


def log_config() -> dict:
    """uvicorn's logging, and the service's own loggers (``ttbi.*``, ``app.*``) at INFO on its console handler:
    what the store did at start, each time history computed."""
    config = copy.deepcopy(LOGGING_CONFIG)
    for name in ("ttbi", "app"):
        config["loggers"][name] = {"handlers": ["default"], "level": "INFO", "propagate": False}
    return config
