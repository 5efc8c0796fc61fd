"""Fixtures of the service tests (see :mod:`support` for the processes they start)."""

from __future__ import annotations

import pytest

from .support import RedisServer, new_database


@pytest.fixture(scope="session")
def redis_server(tmp_path_factory):
    server = RedisServer(tmp_path_factory.mktemp("redis"))
    server.start()
    yield server
    server.kill()


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def database_url(request, tmp_path_factory):
    """Each module that uses this runs once on SQLite and once on a fresh PostgreSQL database."""
    with new_database(request.param, tmp_path_factory.mktemp("db")) as url:
        yield url
