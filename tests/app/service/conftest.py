"""Fixtures of the service tests (see :mod:`support` for the processes they start)."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from .support import PG_ADMIN, RedisServer, pg_admin


@pytest.fixture(scope="session")
def redis_server(tmp_path_factory):
    server = RedisServer(tmp_path_factory.mktemp("redis"))
    server.start()
    yield server
    server.kill()


@contextmanager
def fresh_database(kind: str, tmp_path_factory) -> Iterator[str]:
    """The URL of a new, empty store: a SQLite file in a temporary folder, or a PostgreSQL database dropped
    afterwards (the test is skipped where PostgreSQL is not available)."""
    if kind == "sqlite":
        yield f"sqlite:///{tmp_path_factory.mktemp('db') / 'ttbi.sqlite3'}"
        return
    name = f"ttbi_test_{uuid.uuid4().hex[:12]}"
    try:
        pg_admin(f'CREATE DATABASE "{name}"')
    except Exception as exc:  # no PostgreSQL here
        pytest.skip(f"PostgreSQL not available: {exc}")
    try:
        yield PG_ADMIN.rsplit("/", 1)[0].replace("postgresql://", "postgresql+psycopg://") + f"/{name}"
    finally:
        pg_admin(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def database_url(request, tmp_path_factory):
    """Each module that uses this runs once on SQLite and once on a fresh PostgreSQL database."""
    with fresh_database(request.param, tmp_path_factory) as url:
        yield url


@pytest.fixture
def own_database_url(database_url, tmp_path_factory):
    """A new store of the same kind as ``database_url``, for a test that runs a service with settings of its own:
    no other service's reaper (they share ``database_url``) resends its blocks to another worker."""
    with fresh_database("sqlite" if database_url.startswith("sqlite") else "postgresql", tmp_path_factory) as url:
        yield url
