"""The block task and the reaper as plain functions on a SQLite store, without a broker:
upserts, failed solves, cancellation between speeds, the lease rules, bounded attempts, what the reaper resends."""

from __future__ import annotations

from datetime import timedelta

import pytest
from sqlalchemy import func, select, update

import solver
from app.core import store
from app.core.cache import summary_of
from app.core.config import Settings
from app.core.db import BlockRow, JobRow, SpeedResultRow, create_schema, session_scope, utcnow
from app.service.jobs import check_size, plan
from solver.case import train_cases
from worker.blocks import run_block
from worker.warmup import WARM_UP_CASES, warm_up

from .support import VERIFICATION

SPEEDS = [90.0, 91.0, 92.0]


@pytest.fixture
def settings(tmp_path) -> Settings:
    s = Settings(database_url=f"sqlite:///{tmp_path / 'blocks.sqlite3'}", block_size=3, lease_seconds=30,
                 max_attempts=2, resend_after_seconds=60, reaper_interval=1)
    create_schema(s)
    return s


@pytest.fixture
def job(settings) -> tuple[str, int]:
    """A job of one block of three speeds; returns (job id, block id)."""
    case = solver.parse_case(VERIFICATION)
    summary = summary_of(case)
    with session_scope(settings, write=True) as session:
        row = store.add_case(session, case.model_dump(mode="json"), None)
        job = store.add_job(session, row, SPEEDS, summary, 1.0, settings.block_size, None)
        return job.id, store.unsent_blocks(session, job.id)[0]


def job_row(settings, job_id) -> JobRow:
    with session_scope(settings) as session:
        return session.get(JobRow, job_id)


def results(settings, job_id) -> list[tuple[int, dict]]:
    with session_scope(settings) as session:
        return list(session.execute(select(SpeedResultRow.speed_index, SpeedResultRow.result)
                                    .where(SpeedResultRow.job_id == job_id).order_by(SpeedResultRow.speed_index)))


def set_block(settings, block_id, **values) -> None:
    with session_scope(settings, write=True) as session:
        session.execute(update(BlockRow).where(BlockRow.id == block_id).values(**values))


def test_a_block_stores_every_speed_and_a_rerun_overwrites(settings, job):
    job_id, block_id = job
    assert run_block(settings, block_id, "t1") == "done"
    first = results(settings, job_id)
    assert [i for i, _ in first] == [0, 1, 2] and job_row(settings, job_id).status == "succeeded"
    with session_scope(settings, write=True) as session:  # a rerun of every speed (e.g. after a crash)
        session.execute(SpeedResultRow.__table__.delete().where(SpeedResultRow.speed_index == 1))
        store.upsert_speeds(session, job_id, [store.Finished(i, SPEEDS[i], {**r, "rerun": True}) for i, r in first])
        assert session.scalar(select(func.count()).select_from(SpeedResultRow)) == 3
    assert all(r.get("rerun") for _, r in results(settings, job_id))
    assert run_block(settings, block_id, "t2").startswith("skipped: job is succeeded")


def test_a_failed_solve_fails_the_job_with_the_reason_and_it_stays_failed(settings, job):
    job_id, block_id = job

    def solve(model, speed):
        if speed == 91.0:
            raise ValueError("singular effective matrix")
        return solver.solve_speed(model, speed)

    assert run_block(settings, block_id, "t1", solve=solve) == "failed"
    failed = job_row(settings, job_id)
    assert failed.status == "failed" and failed.error == ("the solver failed at 91 m/s: ValueError: singular "
                                                          "effective matrix")
    with session_scope(settings, write=True) as session:
        assert not store.set_status(session, job_id, "succeeded")  # terminal states are final
        assert not store.finish_if_complete(session, job_id)
    assert job_row(settings, job_id).status == "failed"


class OutOfTime(Exception):
    """Stands for Celery's SoftTimeLimitExceeded (raised by its signal handler)."""


@pytest.mark.parametrize("numba_wrapped", [False, True])
def test_a_block_out_of_time_fails_its_job_with_the_time_limit(settings, job, numba_wrapped):
    """The soft limit can strike while a numba kernel returns: CPython then raises SystemError ("… returned a
    result with an exception set") from the handler's exception. Both read as the time limit."""
    job_id, block_id = job

    def solve(model, speed):
        if speed < 91.0:
            return solver.solve_speed(model, speed)
        if not numba_wrapped:
            raise OutOfTime()
        try:
            raise OutOfTime()
        except OutOfTime as limit:
            raise SystemError("CPUDispatcher(<function f>) returned a result with an exception set") from limit

    assert run_block(settings, block_id, "t1", solve=solve, stop_errors=(OutOfTime,)) == "failed"
    failed = job_row(settings, job_id)
    assert failed.status == "failed" and "exceeded the time limit of" in failed.error, failed.error
    assert failed.error.endswith("at 91 m/s") and [i for i, _ in results(settings, job_id)] == [0]


def test_a_block_checks_the_job_between_speeds(settings, job):
    job_id, block_id = job

    def solve_then_cancel(model, speed):
        with session_scope(settings, write=True) as session:
            store.set_status(session, job_id, "cancelled", "cancelled by request")
        return solver.solve_speed(model, speed)

    assert run_block(settings, block_id, "t1", solve=solve_then_cancel) == "stopped"
    assert results(settings, job_id) == [] and job_row(settings, job_id).status == "cancelled"
    with session_scope(settings) as session:  # the stopped block lets go: nothing of the job is running
        assert session.get(BlockRow, block_id).state == "cancelled"


def test_lease_rules(settings, job):
    job_id, block_id = job
    with session_scope(settings, write=True) as session:
        claim = store.claim_block(session, block_id, "t1", "host:1", settings)
        assert claim.attempts == 1 and [t.index for t in claim.todo] == [0, 1, 2]
        assert store.claim_block(session, block_id, "t2", "host:2", settings).startswith("block is running")
        assert store.claim_block(session, block_id, "t1", "host:3", settings).attempts == 2  # redelivered
    set_block(settings, block_id, heartbeat_at=utcnow() - timedelta(seconds=31))
    with session_scope(settings, write=True) as session:  # expired: anyone may take it, but attempts are used up
        assert store.claim_block(session, block_id, "t4", "host:4", settings) == "too many attempts"
    failed = job_row(settings, job_id)
    assert failed.status == "failed" and "block 0 (speeds 90 to 92 m/s) was started 2 times" in failed.error


def test_a_lost_lease_stops_the_old_delivery(settings, job):
    job_id, block_id = job
    with session_scope(settings, write=True) as session:
        claim = store.claim_block(session, block_id, "old", "host:1", settings)
    set_block(settings, block_id, heartbeat_at=utcnow() - timedelta(seconds=31))
    with session_scope(settings, write=True) as session:
        assert store.claim_block(session, block_id, "new", "host:2", settings).attempts == 2
        assert not store.record_speeds(session, claim, "old", [store.Finished(0, 90.0, {"speed": 90.0})])
    assert results(settings, job_id) == []


def test_reaper_resends_what_was_lost(settings, job):
    job_id, block_id = job
    now = utcnow()
    with session_scope(settings, write=True) as session:
        assert store.reap(session, settings, now) == []  # just created: the API sends it itself
        assert store.reap(session, settings, now + timedelta(seconds=5)) == [block_id]  # broker was down
        store.mark_sent(session, [block_id])
        assert store.reap(session, settings, now + timedelta(seconds=5)) == []
        assert store.reap(session, settings, utcnow() + timedelta(seconds=61)) == [block_id]  # message lost
        store.mark_sent(session, [block_id])
        assert store.reap(session, settings, utcnow() + timedelta(seconds=61)) == []  # second wait is twice as long
        assert store.reap(session, settings, utcnow() + timedelta(seconds=121)) == [block_id]
        store.claim_block(session, block_id, "t1", "host:1", settings)
        assert store.reap(session, settings, utcnow() + timedelta(seconds=10)) == []  # leased
        assert store.reap(session, settings, utcnow() + timedelta(seconds=31)) == [block_id]  # worker died
        assert session.get(BlockRow, block_id).state == "pending"


def test_reaper_lock_is_held_by_one_at_a_time(settings):
    with session_scope(settings, write=True) as session:
        assert store.acquire_lock(session, "reaper", "api-1", ttl=5)
        assert not store.acquire_lock(session, "reaper", "api-2", ttl=5)
        assert store.acquire_lock(session, "reaper", "api-1", ttl=5)  # renewed by its holder
        session.execute(update(store.LockRow).values(expires_at=utcnow() - timedelta(seconds=1)))
        assert store.acquire_lock(session, "reaper", "api-2", ttl=5)


def test_an_envelope_block_runs_each_train_and_its_label_names_them(settings):
    """Speed index t·S + j is train t at speed j: a block across the boundary of two trains solves each
    train's model, and its label names each train with its speeds."""
    trains = [{"library": "lou2007-table1", "model": "full"}, {"library": "lou2007-table1", "model": "moving_force"}]
    case = solver.parse_case({**{k: v for k, v in VERIFICATION.items() if k not in ("vehicle", "train")},
                              "name": "two trains", "trains": trains})
    sizes, problem = check_size(case, [90.0, 91.0], settings)
    assert problem is None
    planned = plan(case, [90.0, 91.0], sizes)
    with session_scope(settings, write=True) as session:
        row = store.add_case(session, case.model_dump(mode="json"), None)
        job = store.add_job(session, row, planned.speeds, planned.summary, planned.size, 3, None,
                            trains=planned.trains)
        first, second = [session.get(BlockRow, b) for b in store.unsent_blocks(session, job.id)]
        assert store.block_label(first, job) == ("block 0 (lou2007-table1 at speeds 90 to 91 m/s, "
                                                 "lou2007-table1#1 at speeds 90 to 90 m/s)")
        assert store.block_label(second, job) == "block 1 (lou2007-table1#1 at speeds 91 to 91 m/s)"
        claim = store.claim_block(session, first.id, "t1", "host:1", settings)
        assert [tuple(t)[:3] for t in claim.todo] == [(0, 0, 90.0), (1, 0, 91.0), (2, 1, 90.0)]
        block_ids = [first.id, second.id]
    for block_id in block_ids:
        assert run_block(settings, block_id, "t1") == "done"  # the claim above, delivered again
    stored = dict(results(settings, job.id))
    for k, (t, speed) in enumerate([(0, 90.0), (0, 91.0), (1, 90.0), (1, 91.0)]):
        expected = solver.solve_speed(solver.build_model(train_cases(case)[t][1]), speed)
        assert stored[k]["speed"] == speed
        assert stored[k]["monitors"] == expected["monitors"], (k, t)  # the same solve, stored as JSON
    assert stored[0]["monitors"] != stored[2]["monitors"]  # the two trains differ at 90 m/s
    assert job_row(settings, job.id).status == "succeeded"


def test_the_worker_warm_up_runs_both_solution_paths(caplog):
    """The warm-up the worker runs before it forks its pool: its cases are valid, one on each path and, on the
    finite elements, one for each contact model (each has a kernel of its own)."""
    cases = [solver.parse_case(d) for d in WARM_UP_CASES]
    assert [c.analysis.solution for c in cases] == ["finite_element", "finite_element", "modal"]
    assert [c.contact_model.model for c in cases[:2]] == ["hertz", "rigid"]
    with caplog.at_level("INFO", logger="worker.warmup"):
        assert warm_up()
    assert "solver kernels loaded" in caplog.text
