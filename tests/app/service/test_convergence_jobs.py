"""A job whose case asks for a convergence check (analysis.convergence_check), run by the block task as a plain
function on SQLite and PostgreSQL: the convergence solves are planned in its size, added as blocks once its
sweep is stored, and its results carry the same convergence block as ``ttbi sweep`` writes."""

from __future__ import annotations

import copy

import pytest
from sqlalchemy import select

import solver
from app.core import store
from app.core.config import Settings
from app.core.db import BlockRow, JobRow, create_schema, session_scope
from app.service import results
from app.service.jobs import check_size, plan
from solver.post.convergence import reported_peaks
from worker.blocks import run_block

from .support import VERIFICATION

SPEEDS = [90.0, 93.0, 96.0]


@pytest.fixture(scope="module")
def settings(database_url) -> Settings:
    s = Settings(database_url=database_url, block_size=4, lease_seconds=30, max_attempts=2)
    create_schema(s)
    return s


def checked_case() -> solver.Case:
    d = copy.deepcopy(VERIFICATION)
    d["analysis"]["convergence_check"] = True
    return solver.parse_case(d)


def blocks(settings, job_id) -> list[BlockRow]:
    with session_scope(settings) as session:
        return list(session.scalars(select(BlockRow).where(BlockRow.job_id == job_id).order_by(BlockRow.index)))


def test_the_convergence_check_is_planned_solved_after_the_sweep_and_reported(settings):
    case = checked_case()
    sizes, problem = check_size(case, SPEEDS, settings)
    assert problem is None
    planned = plan(case, SPEEDS, sizes)
    sweep = sum(s.dof_steps for s in sizes)
    # at most one run per reported peak (5 here, capped by the 3 speeds), each at Δt/2 and at l/2
    assert len(reported_peaks(case)) == 5 and planned.size > 2 * sweep
    assert planned.summary["convergence"] == {"runs": None}
    with session_scope(settings, write=True) as session:
        row = store.add_case(session, case.model_dump(mode="json"), None)
        job_id = store.add_job(session, row, SPEEDS, planned.summary, planned.size, settings.block_size, None).id
    (first,) = blocks(settings, job_id)
    assert run_block(settings, first.id, "t1") == "done"
    with session_scope(settings) as session:
        job = session.get(JobRow, job_id)
        assert job.status == "running" and store.progress(session, [job_id])[job_id] == 3
        assert job.summary["convergence"] == {"runs": [[0, 2]]}  # every peak governs at 96 m/s
    added = blocks(settings, job_id)[1:]
    assert [(b.lo, b.hi, b.state) for b in added] == [(3, 5, "pending")]  # Δt/2 and l/2 at 96 m/s
    assert store.block_label(added[0], job) == "block 1 (convergence check)"
    assert run_block(settings, added[0].id, "t2") == "done"
    with session_scope(settings) as session:
        assert session.get(JobRow, job_id).status == "succeeded"
        assert store.progress(session, [job_id])[job_id] == 3
        doc = results.document(session, job_id, None, partial=False)
    expected = solver.run_sweep(case, speeds=SPEEDS)
    assert doc["convergence"] == expected["convergence"]
    assert doc["convergence"]["passed"] and doc["convergence"]["runs"][0]["speed"] == 96.0
    assert doc["monitors"] == expected["monitors"] and doc["running_safety"] == expected["running_safety"]


def test_a_convergence_check_too_large_for_the_limits_is_refused_by_its_field(settings):
    case = checked_case()
    sizes, problem = check_size(case, SPEEDS, settings)
    small = settings.model_copy(update={"max_job_size": 1.5 * sum(s.dof_steps for s in sizes)})
    _, problem = check_size(case, SPEEDS, small)
    assert problem is not None and "with its convergence check" in problem.msg
    plain = solver.parse_case(VERIFICATION)
    assert check_size(plain, SPEEDS, small)[1] is None
    d = copy.deepcopy(VERIFICATION)
    d["analysis"].update(convergence_check=True, time_step_refinement=16)  # Δt/2 would need a factor of 32
    _, problem = check_size(solver.parse_case(d), SPEEDS[:1], settings.model_copy(update={"max_job_size": 1e15,
                                                                                         "max_memory_bytes": 1e15}))
    assert problem.field == ("analysis", "convergence_check") and "cannot refine" in problem.msg
    assert "$.analysis.time_step_refinement" in problem.msg
