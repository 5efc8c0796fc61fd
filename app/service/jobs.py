"""The job service: validate, plan, store and dispatch a sweep (:func:`submit`), for the jobs routes and,
one job per variant, for studies (:mod:`app.service.studies`).

Planning sizes a job before anything is stored: DOF × time steps, summed over its speeds (the steps of each
speed include dt_max and the tail) and its trains, and over the solves of its convergence check where the case
asks for one (:func:`convergence_work`: an upper bound, since the governing speeds are known only once the
sweep is stored), is refused above ``TTBI_MAX_JOB_SIZE``.  The summary of
the case (:func:`app.core.cache.summary_of`) is computed then and stored with the job.

A job over several trains (``trains``, or the HSLM-A family) runs every train at every speed (speed
index ``t·S + j``, :mod:`app.core.store`); it stores ``{"per_train": [{"name", "summary"}, ...]}``, each
train's summary in the order of :func:`solver.case.train_cases`, and its results document is the envelope
of the trains' documents (:mod:`app.service.results`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

import solver
from app.core import cache, store
from app.core.config import Settings
from app.core.db import ACTIVE, CANCELLED, CaseRow, JobRow, session_scope
from app.models import JobCreate, JobPublic, JobsPublic, Progress
from app.service.dispatch import send_blocks
from app.service.errors import Refused
from solver.case import json_path, train_cases
from solver.case.size import CaseSize, memory_problem, size_of_case
from solver.post.convergence import convergence_cases, reported_peaks

#: One model build (and summary) at a time per API process: a build's memory is bounded by TTBI_MAX_MEMORY_BYTES.
_building = threading.Lock()


@dataclass(frozen=True)
class Plan:
    """A job checked and sized, ready to store: its case, speeds [m/s], the summary to store, its size
    (DOF × time steps) and how many trains run."""

    case: solver.Case
    speeds: list[float]
    summary: dict
    size: float
    trains: int


def job_public(job: JobRow, done: int) -> JobPublic:
    base = f"/v1/jobs/{job.id}"
    return JobPublic(id=job.id, case_id=job.case_id, status=job.status, progress=Progress(done=done, total=job.total),
                     speeds=job.speeds, size=job.size, created_at=job.created_at, started_at=job.started_at,
                     finished_at=job.finished_at, error=job.error,
                     links={"self": base, "results": f"{base}/results", "csv": f"{base}/results.csv",
                            "xlsx": f"{base}/results.xlsx", "report": f"{base}/report.pdf",
                            "case": f"/v1/cases/{job.case_id}"})


def job_or_404(session: Session, job_id: str, owner: str | None) -> JobRow:
    job = store.get_owned(session, JobRow, job_id, owner)
    if job is None:
        raise Refused(404, "Job not found")
    return job


def case_or_404(session: Session, case_id: str, owner: str | None) -> CaseRow:
    row = store.get_case(session, case_id, owner)
    if row is None:
        raise Refused(404, "Case not found")
    return row


def store_case(settings: Settings, case: solver.Case, owner: str | None) -> CaseRow:
    """``POST /v1/cases``: store a parsed case for the owner's jobs (``case_id``) and studies (``base_case_id``)."""
    with session_scope(settings, write=True) as session:
        return store.add_case(session, case.model_dump(mode="json"), owner)


@dataclass(frozen=True)
class TooLarge:
    """Why a job is refused by its size: the field of the case to change (``()``: its speeds) and the message."""

    field: tuple[str, ...]
    msg: str


def convergence_work(case: solver.Case, speeds: list[float]) -> tuple[float, float]:
    """(DOF × time steps, memory [bytes]) of the convergence check of a job at most: every reported peak
    (:func:`solver.post.convergence.reported_peaks`) governing at its own run, each solved in every refinement
    at the costliest speed of the costliest train; nothing where the case asks for no check."""
    if not case.analysis.convergence_check:
        return 0.0, 0.0
    runs = min(len(reported_peaks(case)), len(train_cases(case)) * len(speeds))
    work, memory = 0.0, 0.0
    for cases in convergence_cases(case).values():
        sizes = [size_of_case(sub, speeds) for sub in cases]
        work += runs * max(s.n_dof * n for s in sizes for n in s.steps)
        memory = max(memory, *(max(s.memory) for s in sizes))
    return work, memory


def check_size(case: solver.Case, speeds: list[float], settings: Settings) -> tuple[list[CaseSize], TooLarge | None]:
    """The sizes of the job running ``case`` at ``speeds`` (one per train, :func:`solver.case.size.size_of_case`,
    from the case alone: nothing is built) and why it is over the limits (None if it is not).  A convergence
    check (:func:`convergence_work`) counts with the job's work and memory."""
    subs = [sub for _, sub in train_cases(case)]
    sizes = [size_of_case(sub, speeds) for sub in subs]
    try:
        convergence, convergence_memory = convergence_work(case, speeds)
    except solver.CaseError as exc:  # the refined case breaks a limit of the schema (e.g. its time steps)
        return sizes, TooLarge(("analysis", "convergence_check"),
                               f"the convergence check cannot refine this case: {exc}")
    work = sum(s.dof_steps for s in sizes) + convergence
    if convergence_memory > settings.max_memory_bytes:
        return sizes, TooLarge(("analysis", "convergence_check"), f"the convergence check needs too much memory: a "
                               f"refined solve needs about {convergence_memory / 1e9:.3g} GB, above the limit of "
                               f"{settings.max_memory_bytes / 1e9:.3g} GB (TTBI_MAX_MEMORY_BYTES); use fewer "
                               f"analysis.time_steps, a longer mesh.element_length, or no convergence check")
    if work > settings.max_job_size:
        parts = (f"{sizes[0].n_dof} DOF × {sizes[0].dof_steps / sizes[0].n_dof / len(speeds):.0f} time steps"
                 if len(sizes) == 1 else f"{len(sizes)} trains, DOF × time steps summed over them")
        fewer = "fewer speeds, fewer trains" if len(sizes) > 1 else "fewer speeds"
        check = f" with its convergence check ({convergence:.3g})" if convergence else ""
        return sizes, TooLarge((), f"the job is too large: {parts} × {len(speeds)} speeds{check} = {work:.3g}, above "
                                   f"the limit of {settings.max_job_size:.3g} (TTBI_MAX_JOB_SIZE); run {fewer} or "
                                   f"fewer time steps")
    for sub, size in zip(subs, sizes, strict=True):
        if problem := memory_problem(sub, size, settings.max_memory_bytes, "TTBI_MAX_MEMORY_BYTES"):
            return sizes, TooLarge(*problem)
    return sizes, None


def plan(case: solver.Case, speeds: list[float], sizes: list[CaseSize]) -> Plan:
    """The job running ``case`` at ``speeds``, sized by :func:`check_size`, with its summary: the models are
    built here, one at a time per API process (:data:`_building`), only for jobs within the limits."""
    parts = train_cases(case)
    with _building:
        summaries = [cache.summary_of(sub) for _, sub in parts]
    size = sum(s.dof_steps for s in sizes) + convergence_work(case, speeds)[0]
    check = {store.CONVERGENCE: {"runs": None}} if case.analysis.convergence_check else {}
    if not case.several_trains:
        return Plan(case, speeds, summaries[0] | check, size, 1)
    summary = {"per_train": [{"name": name, "summary": s} for (name, _), s in zip(parts, summaries)]}
    return Plan(case, speeds, summary | check, size, len(parts))


def _refuse_over_capacity(session: Session, owner: str | None, settings: Settings) -> None:
    if owner is not None and store.count_active_jobs(session, owner) >= settings.max_active_jobs_per_token:
        raise Refused(429, f"Too many active jobs: at most {settings.max_active_jobs_per_token} queued or running "
                           f"per token")


def submit(settings: Settings, owner: str | None, job: Plan, case_id: str | None = None,
           idempotency_key: str | None = None, request_hash: str | None = None) -> JobRow:
    """Store a planned job, with its case unless it runs the stored case ``case_id``, and send its blocks.

    The job and its blocks are committed before any block is sent; a broker that is down leaves them
    ``pending`` for the reaper.

    Raises
    ------
    Refused
        429 when the owner has ``TTBI_MAX_ACTIVE_JOBS_PER_TOKEN`` active jobs (counted in the write transaction).
    sqlalchemy.exc.IntegrityError
        When another job took this ``idempotency_key`` meanwhile (nothing is stored).
    """
    with session_scope(settings, write=True) as session:
        _refuse_over_capacity(session, owner, settings)
        row = store.get_case(session, case_id, owner) if case_id else store.add_case(
            session, job.case.model_dump(mode="json"), owner)
        stored = store.add_job(session, row, job.speeds, job.summary, job.size, settings.block_size, owner,
                               idempotency_key, request_hash, job.trains)
        blocks = store.unsent_blocks(session, stored.id)
    send_blocks(settings, blocks)
    return stored


def _replay(job: JobRow, request_hash: str, settings: Settings) -> tuple[JobRow, int]:
    if job.request_hash != request_hash:
        raise Refused(422, "This Idempotency-Key was used with a different request")
    with session_scope(settings) as session:
        return job, store.progress(session, [job.id])[job.id]


def create_job(request: JobCreate, settings: Settings, owner: str | None, idempotency_key: str | None,
               request_hash: str) -> tuple[JobRow, int]:
    """``POST /v1/jobs``: the job queued and its stored speeds (none), or the job this ``idempotency_key``
    created (422 if that was another request: ``request_hash`` differs)."""
    with session_scope(settings) as session:
        if idempotency_key and (job := store.by_idempotency_key(session, JobRow, owner, idempotency_key)):
            return _replay(job, request_hash, settings)
        case = request.case
        if request.case_id is not None:
            row = case_or_404(session, request.case_id, owner)
            case = cache.stored_case(row.id, lambda: row.document)
        _refuse_over_capacity(session, owner, settings)  # before planning: sizing builds the model
    speeds = request.speeds.values() if request.speeds is not None else case.analysis.speeds.values()
    sizes, problem = check_size(case, speeds, settings)
    if problem:
        if problem.field:
            loc = ["case", *problem.field] if request.case_id is None else ["case_id"]
        else:
            loc = ["speeds"] if request.speeds is not None else []
        raise solver.CaseError([{"loc": loc, "path": json_path(tuple(loc)), "msg": problem.msg}])
    planned = plan(case, speeds, sizes)
    try:
        return submit(settings, owner, planned, request.case_id, idempotency_key, request_hash), 0
    except IntegrityError:  # the same Idempotency-Key raced in: answer with the job that won
        with session_scope(settings) as session:
            job = store.by_idempotency_key(session, JobRow, owner, idempotency_key)
        if job is None:
            raise
        return _replay(job, request_hash, settings)


def jobs_page(session: Session, owner: str | None, limit: int, offset: int) -> JobsPublic:
    """A page of the owner's jobs, newest first."""
    rows, count = store.list_jobs(session, owner, limit, offset)
    done = store.progress(session, [j.id for j in rows])
    return JobsPublic(data=[job_public(j, done[j.id]) for j in rows], count=count, limit=limit, offset=offset)


def read_job(session: Session, job_id: str, owner: str | None) -> JobPublic:
    job = job_or_404(session, job_id, owner)
    return job_public(job, store.progress(session, [job.id])[job.id])


def cancel_job(settings: Settings, job_id: str, owner: str | None) -> tuple[JobRow, int]:
    """Cancel a queued or running job (again: no change; a finished one: 409); the job and its stored speeds."""
    with session_scope(settings, write=True) as session:
        job = job_or_404(session, job_id, owner)
        if job.status in ACTIVE:
            store.set_status(session, job.id, CANCELLED, "cancelled by request")
        elif job.status != CANCELLED:
            raise Refused(409, f"Job already {job.status}")
        session.refresh(job)
        return job, store.progress(session, [job.id])[job.id]


def cancel_jobs(settings: Settings, job_ids: list[str], reason: str) -> None:
    """Cancel these jobs (those still active) with ``reason``."""
    with session_scope(settings, write=True) as session:
        for job_id in job_ids:
            store.set_status(session, job_id, CANCELLED, reason)
