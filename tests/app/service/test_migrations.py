"""Schema migrations on real SQLite and PostgreSQL: a store of release 0.1 (tables made by ``create_all``, with
rows, no ``alembic_version``) is upgraded in place and keeps its rows; a new store is made by the migrations;
either way the tables are the models' (alembic's ``compare_metadata`` finds no difference: a change of a table in
app/core/db.py without its revision fails here); processes that start at once migrate one at a time."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import MetaData, create_engine, inspect

from app.core import db, store
from app.core.config import Settings

DATA = Path(__file__).with_name("data")
CASE = {"name": "kept", "train": "HSLM-A1"}


@pytest.fixture
def store_url(own_database_url):
    """An empty store of its own for each test (migrations change the schema), on SQLite and PostgreSQL."""
    yield own_database_url
    db.close_engines()  # before PostgreSQL drops the database


@pytest.fixture
def settings(store_url):
    return Settings(database_url=store_url)


def run_sql(database_url: str, statements: list[str]) -> None:
    engine = create_engine(database_url)
    try:
        with engine.begin() as conn:
            for statement in statements:
                conn.exec_driver_sql(statement)
    finally:
        engine.dispose()


def make_release_01_store(database_url: str) -> None:
    """The tables as release 0.1's ``create_all`` made them (``data/store-0.1-<backend>.sql``), and one row in
    each of cases, jobs, blocks and speed_results, written as that release wrote them."""
    backend = "postgresql" if database_url.startswith("postgresql") else "sqlite"
    ddl = [s for s in (DATA / f"store-0.1-{backend}.sql").read_text().split(";\n") if "CREATE" in s]
    created = "'2026-11-02 10:00:00+00:00'" if backend == "postgresql" else "'2026-11-02 10:00:00.000000'"
    run_sql(database_url, ddl + [
        f"INSERT INTO cases (id, owner, name, document, created_at) VALUES ('c1', 'alice', 'kept', "
        f"'{{\"name\": \"kept\", \"train\": \"HSLM-A1\"}}', {created})",
        f"INSERT INTO jobs (id, case_id, owner, owner_key, status, speeds, total, summary, size, created_at) "
        f"VALUES ('j1', 'c1', 'alice', 'alice', 'succeeded', '[90.0, 91.0]', 2, '{{\"dof\": 42}}', 1.5, {created})",
        'INSERT INTO blocks (job_id, "index", lo, hi, state, attempts, sends) VALUES (\'j1\', 0, 0, 2, \'done\', 1, 1)',
        f"INSERT INTO speed_results (job_id, speed_index, speed, result, stored_at) "
        f"VALUES ('j1', 1, 91.0, '{{\"dmf\": 1.25}}', {created})",
    ])


def revision(database_url: str) -> str | None:
    engine = create_engine(database_url)
    try:
        with engine.connect() as conn:
            return MigrationContext.configure(conn).get_current_revision()
    finally:
        engine.dispose()


def schema_differences(database_url: str) -> list:
    engine = create_engine(database_url)
    try:
        with engine.connect() as conn:
            return compare_metadata(MigrationContext.configure(conn, opts={"compare_type": True}), db.Base.metadata)
    finally:
        engine.dispose()


def head() -> str:
    return ScriptDirectory.from_config(db.alembic_config()).get_current_head()


def test_a_release_01_store_is_upgraded_in_place_and_keeps_its_rows(store_url, settings):
    make_release_01_store(store_url)
    assert revision(store_url) is None
    db.create_schema(settings)
    assert revision(store_url) == head()
    assert schema_differences(store_url) == []
    with db.session_scope(settings) as session:
        case = store.get_case(session, "c1", "alice")
        job = store.get_owned(session, db.JobRow, "j1", "alice")
        # read back as the release-0.1 case it is: it runs as the paper preset (solver.case.upgrade_stored_case)
        assert (case.name, case.document, case.created_at.isoformat()) == (
            "kept", {**CASE, "preset": "paper"}, "2026-11-02T10:00:00+00:00")
        assert (job.status, job.speeds, job.summary, job.size) == ("succeeded", [90.0, 91.0], {"dof": 42}, 1.5)
        assert store.stored_by_train(session, job) == [{1: {"dmf": 1.25}}]
        assert session.query(db.BlockRow).one().state == "done"
    # the next block gets the next id (SQLite's rowid, PostgreSQL's sequence carried over)
    with db.session_scope(settings, write=True) as session:
        session.add(db.BlockRow(job_id="j1", index=1, lo=2, hi=2))
    with db.session_scope(settings) as session:
        assert [b.id for b in session.query(db.BlockRow).order_by(db.BlockRow.id)] == [1, 2]


def test_a_new_store_is_made_by_the_migrations_and_a_second_start_changes_nothing(store_url, settings):
    db.create_schema(settings)
    assert revision(store_url) == head()
    assert schema_differences(store_url) == []
    with db.session_scope(settings) as session:
        tables = set(inspect(session.connection()).get_table_names())
    assert tables == set(db.Base.metadata.tables) | {"alembic_version"}
    db.create_schema(settings)
    assert revision(store_url) == head()


def test_processes_starting_at_once_migrate_one_at_a_time(store_url, settings):
    """Four starts at once on a new store (the API and three workers): all succeed, the schema is made once."""
    errors: list[BaseException] = []

    def start() -> None:
        try:
            db.create_schema(settings)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=start) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert revision(store_url) == head()
    assert schema_differences(store_url) == []


def test_the_baseline_revision_is_release_01s_schema(store_url, settings):
    """The first revision makes exactly the tables of release 0.1 (``data/store-0.1-*.sql``), which is why a
    store of that release is only marked as it."""
    make_release_01_store(store_url)
    release_01 = MetaData()
    engine = create_engine(store_url)
    release_01.reflect(engine)
    release_01.drop_all(engine)
    with db.migration_transaction(settings) as conn:
        command.upgrade(db.alembic_config(conn), db.BASELINE)
    with engine.connect() as conn:
        context = MigrationContext.configure(conn, opts={"compare_type": True})
        assert compare_metadata(context, release_01) == []
    engine.dispose()
