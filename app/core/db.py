"""Tables of the store and the per-process engine.

The store (SQLAlchemy 2) is the source of truth: cases, jobs, the blocks of
speeds a job is split into, and one row per stored speed, keyed by
(job, speed index).  A Celery message only carries a block id.

SQLite (the embedded default) runs in WAL mode with a busy timeout, and every
write transaction starts with ``BEGIN IMMEDIATE`` so two writers queue on the
busy timeout instead of failing on a lock upgrade.  Engines are created lazily,
per process: a forked worker child drops the engine it inherited
(:func:`forget_engine`) and opens its own connections.

The schema is versioned by the migrations of :mod:`app.core.migrations` (Alembic):
every process brings its database to the newest one at start (:func:`create_schema`),
and a change of a table below is a new revision there.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import TypeVar

from alembic import command
from alembic.config import Config as AlembicConfig
from sqlalchemy import (
    JSON,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
    create_engine,
    event,
    inspect,
)
from sqlalchemy.engine import Connection, Engine, make_url
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker
from sqlalchemy.pool import NullPool

from app.core.config import Settings
from solver.case import upgrade_stored_case

log = logging.getLogger(__name__)
T = TypeVar("T")

QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED = "queued", "running", "succeeded", "failed", "cancelled"
ACTIVE = (QUEUED, RUNNING)
TERMINAL = (SUCCEEDED, FAILED, CANCELLED)
# block states: pending (not yet sent), sent, running (leased), done, failed, cancelled
PENDING, SENT, DONE = "pending", "sent", "done"


def utcnow() -> datetime:
    return datetime.now(UTC)


def new_id() -> str:
    return uuid.uuid4().hex


class UTCDateTime(TypeDecorator):
    """Aware UTC datetimes on every backend (SQLite stores naive text)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        if value is not None and dialect.name == "sqlite":
            value = value.astimezone(UTC).replace(tzinfo=None)
        return value

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        if value is not None and value.tzinfo is None:
            value = value.replace(tzinfo=UTC)
        return value


class StoredCase(TypeDecorator):
    """A case document (JSON), read back as today's schema reads it with the meaning it had when it was
    stored (:func:`solver.case.upgrade_stored_case`): the one place a stored case is loaded, so a case stored
    before a change of the case schema, and a job queued on it, keep their physics."""

    impl = JSON
    cache_ok = True

    def process_result_value(self, value: dict | None, dialect) -> dict | None:
        return None if value is None else upgrade_stored_case(value)


class Base(DeclarativeBase):
    pass


class CaseRow(Base):
    __tablename__ = "cases"
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    owner: Mapped[str | None] = mapped_column(String(64), index=True)
    name: Mapped[str] = mapped_column(String(200))
    document: Mapped[dict] = mapped_column(StoredCase)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class JobRow(Base):
    __tablename__ = "jobs"
    __table_args__ = (UniqueConstraint("owner_key", "idempotency_key"),
                      Index("ix_jobs_owner_created", "owner", "created_at"))
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    case_id: Mapped[str] = mapped_column(ForeignKey("cases.id"))
    owner: Mapped[str | None] = mapped_column(String(64))
    owner_key: Mapped[str] = mapped_column(String(64), default="")  # owner or "": NULLs are never equal in UNIQUE
    status: Mapped[str] = mapped_column(String(16), default=QUEUED, index=True)
    speeds: Mapped[list] = mapped_column(JSON)
    total: Mapped[int] = mapped_column(Integer)
    summary: Mapped[dict] = mapped_column(JSON)
    size: Mapped[float] = mapped_column(Float)
    error: Mapped[str | None] = mapped_column(Text)
    idempotency_key: Mapped[str | None] = mapped_column(String(200))
    request_hash: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, index=True)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class BlockRow(Base):
    __tablename__ = "blocks"
    __table_args__ = (UniqueConstraint("job_id", "index"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)
    lo: Mapped[int] = mapped_column(Integer)  # speed indices lo..hi-1 of the job
    hi: Mapped[int] = mapped_column(Integer)
    state: Mapped[str] = mapped_column(String(16), default=PENDING, index=True)
    # the lease: which delivery holds the block, where it runs, its last heartbeat, how often it was started
    task_id: Mapped[str | None] = mapped_column(String(64))
    owner: Mapped[str | None] = mapped_column(String(200))
    leased_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    sent_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    sends: Mapped[int] = mapped_column(Integer, default=0)
    error: Mapped[str | None] = mapped_column(Text)


class SpeedResultRow(Base):
    __tablename__ = "speed_results"
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id"), primary_key=True)
    speed_index: Mapped[int] = mapped_column(Integer, primary_key=True)
    speed: Mapped[float] = mapped_column(Float)
    result: Mapped[dict] = mapped_column(JSON)
    stored_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class StudyRow(Base):
    """A parametric study: its document (base resolved) and, in StudyJobRow, one job per variant."""

    __tablename__ = "studies"
    __table_args__ = (Index("ix_studies_owner_created", "owner", "created_at"),
                      UniqueConstraint("owner_key", "idempotency_key"))
    id: Mapped[str] = mapped_column(String(32), primary_key=True, default=new_id)
    owner: Mapped[str | None] = mapped_column(String(64))
    owner_key: Mapped[str] = mapped_column(String(64), default="")  # owner or "", as for jobs
    name: Mapped[str] = mapped_column(String(200))
    document: Mapped[dict] = mapped_column(JSON)
    idempotency_key: Mapped[str | None] = mapped_column(String(200))
    request_hash: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, index=True)


class StudyJobRow(Base):
    __tablename__ = "study_jobs"
    study_id: Mapped[str] = mapped_column(ForeignKey("studies.id"), primary_key=True)
    index: Mapped[int] = mapped_column(Integer, primary_key=True)  # the variation's index in the study
    label: Mapped[str] = mapped_column(String(100))
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id"), index=True)


class LockRow(Base):
    """Named leases between processes (the reaper runs one at a time)."""

    __tablename__ = "locks"
    name: Mapped[str] = mapped_column(String(64), primary_key=True)
    holder: Mapped[str] = mapped_column(String(200))
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime)


# --- engines -------------------------------------------------------------------

_engines: dict[str, Engine] = {}
_makers: dict[str, tuple[sessionmaker, sessionmaker]] = {}
_lock = threading.Lock()


def _pool(settings: Settings) -> dict:
    """The connection pool of an engine: as many connections in all as the API has threads, so a request
    never waits for a connection held by another thread that is not using it (routes hold one only
    inside a short transaction); a wait past ``db_pool_timeout`` raises, and the API answers 503."""
    size = min(settings.db_pool_size, settings.api_threads)
    return {"pool_size": size, "max_overflow": settings.api_threads - size, "pool_timeout": settings.db_pool_timeout}


def _sqlite_engine(url, settings: Settings) -> Engine:
    if url.database and url.database != ":memory:":
        Path(url.database).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(url, connect_args={"timeout": settings.sqlite_busy_timeout_ms / 1000,
                                              "check_same_thread": False}, **_pool(settings))

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection, _record) -> None:
        dbapi_connection.isolation_level = None  # SQLAlchemy emits BEGIN itself (below)
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={int(settings.sqlite_busy_timeout_ms)}")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn) -> None:
        conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get("ttbi_write") else "BEGIN")

    return engine


def get_engine(settings: Settings) -> Engine:
    """This process's engine for ``settings.database_url`` (created on first use)."""
    key = settings.database_url.get_secret_value()
    with _lock:
        if key not in _engines:
            url = make_url(key)
            if url.get_backend_name() == "sqlite":
                engine = _sqlite_engine(url, settings)
            else:
                engine = create_engine(url, pool_pre_ping=True, **_pool(settings))
            _engines[key] = engine
            _makers[key] = (sessionmaker(engine, expire_on_commit=False),
                            sessionmaker(engine.execution_options(ttbi_write=True), expire_on_commit=False))
        return _engines[key]


def probe(settings: Settings, timeout: float = 2.0) -> None:
    """``SELECT 1`` on a connection of its own (not the pool's, which busy requests may hold), failing after
    ``timeout`` seconds: ``/health`` answers even when every pooled connection is taken."""
    url = make_url(settings.database_url.get_secret_value())
    args = ({"timeout": timeout, "check_same_thread": False} if url.get_backend_name() == "sqlite"
            else {"connect_timeout": max(1, round(timeout))})
    engine = create_engine(url, poolclass=NullPool, connect_args=args)
    try:
        with engine.connect() as conn:
            conn.exec_driver_sql("SELECT 1")
    finally:
        engine.dispose()


def forget_engine() -> None:
    """In a forked child: drop inherited engines without closing the parent's connections."""
    with _lock:
        for engine in _engines.values():
            engine.dispose(close=False)
        _engines.clear()
        _makers.clear()


def close_engines() -> None:
    """Close every connection of this process and drop its engines."""
    with _lock:
        for engine in _engines.values():
            engine.dispose()
        _engines.clear()
        _makers.clear()


def is_busy(exc: DBAPIError) -> bool:
    """A SQLite lock still held after the busy timeout ("database is locked")."""
    return isinstance(exc, OperationalError) and "database is locked" in str(exc.orig)


def backend_name(settings: Settings) -> str:
    return make_url(settings.database_url.get_secret_value()).get_backend_name()


@contextlib.contextmanager
def session_scope(settings: Settings, write: bool = False) -> Iterator[Session]:
    """A short transaction: commits on success, rolls back on error."""
    get_engine(settings)
    maker = _makers[settings.database_url.get_secret_value()][1 if write else 0]
    with maker() as session, session.begin():
        yield session


def connection_lost(exc: BaseException) -> bool:
    """A transaction failed because of its connection (dropped, server restarting, SQLite busy): worth another
    try on a fresh connection."""
    return isinstance(exc, (OperationalError, InterfaceError)) or (
        isinstance(exc, DBAPIError) and exc.connection_invalidated)


def transact(settings: Settings, work: Callable[..., T], *args, write: bool = True) -> T:
    """``work(session, *args)`` in a short transaction, tried again on a fresh connection, after a short wait
    (0.1 s doubling to 2 s), while it fails on its connection (:func:`connection_lost`) and
    ``db_retry_seconds`` have not passed: a database blip of a few seconds delays the work that long
    and no longer.  ``work`` must be safe to run again (the store's operations are: upserts, and updates
    guarded by the state they expect)."""
    deadline = time.monotonic() + settings.db_retry_seconds
    wait = 0.1
    while True:
        try:
            with session_scope(settings, write=write) as session:
                return work(session, *args)
        except DBAPIError as exc:
            if not connection_lost(exc) or time.monotonic() + wait > deadline:
                raise
            log.warning("store transaction failed on its connection (%s): trying again in %.1f s",
                        type(exc.orig).__name__, wait)
            time.sleep(wait)
            wait = min(2 * wait, 2.0)


#: The migrations (Alembic) and the revision that is the schema of release 0.1, which ``create_all`` made.
MIGRATIONS = Path(__file__).with_name("migrations")
BASELINE = "0001"
#: The key of PostgreSQL's advisory lock that one process at a time holds while it migrates.
MIGRATION_LOCK = 0x7474_6269


def alembic_config(connection: Connection | None = None) -> AlembicConfig:
    """Alembic's configuration for :data:`MIGRATIONS`, running on ``connection`` (and its transaction)."""
    config = AlembicConfig(str(MIGRATIONS / "alembic.ini"))
    config.attributes["connection"] = connection
    return config


@contextlib.contextmanager
def migration_transaction(settings: Settings) -> Iterator[Connection]:
    """A write transaction that one process at a time holds, to migrate in (SQLite: ``BEGIN IMMEDIATE``;
    PostgreSQL: an advisory lock held to the end of the transaction).  DDL is transactional on both: a
    migration that fails leaves the tables as they were."""
    with get_engine(settings).execution_options(ttbi_write=True).begin() as conn:
        if conn.dialect.name == "postgresql":
            conn.exec_driver_sql(f"SELECT pg_advisory_xact_lock({MIGRATION_LOCK})")
        yield conn


def create_schema(settings: Settings) -> None:
    """Bring the store's tables to the newest migration, in place (the API and every worker call this at
    start, one at a time: :func:`migration_transaction`): a new database gets every migration; a database
    of release 0.1 (tables made by ``create_all``, no ``alembic_version``) is first marked as
    :data:`BASELINE`, the schema it has, then gets the migrations after it.  Rows are kept."""
    with migration_transaction(settings) as conn:
        tables = set(inspect(conn).get_table_names())
        config = alembic_config(conn)
        if "alembic_version" not in tables and CaseRow.__tablename__ in tables:
            log.info("store made by create_all (release 0.1): marking it as revision %s", BASELINE)
            command.stamp(config, BASELINE)
        command.upgrade(config, "head")
