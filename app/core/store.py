"""Operations on the store, shared by the API, the block tasks and the reaper.

Every function takes an open :class:`~sqlalchemy.orm.Session` inside a short
transaction (:func:`app.core.db.session_scope`); none of them commits.

Rules kept here:

* A speed's result is upserted under (job, speed index): a re-run overwrites it.
* ``progress`` is a count of stored speeds, never a counter.
* Terminal states are final: every status change is an ``UPDATE ... WHERE
  status IN ('queued', 'running')``.
* A block is leased to one delivery (its Celery task id) at a time; the lease
  is renewed after every speed and holds only while the block is ``running``
  under that task id.
* A job over T trains (an envelope) and S speeds has T·S speed indices: ``k = t·S + j`` is
  train ``t`` at speed ``j``.  The blocks run speed indices; what a worker solves (:class:`Todo`)
  and what the results read (:func:`stored_by_train`) come split into train and speed from here
  (:func:`solver.post.envelope.train_and_speed`).
* A job whose case asks for a convergence check solves its governing runs again after its sweep, in blocks
  added when the sweep is stored (speed indices from T·S on, :func:`add_convergence_blocks`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import NamedTuple

from sqlalchemy import and_, case, func, or_, select, update
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session, defer

from app.core import cache
from app.core.config import Settings
from app.core.db import (
    ACTIVE,
    CANCELLED,
    DONE,
    FAILED,
    PENDING,
    QUEUED,
    RUNNING,
    SENT,
    SUCCEEDED,
    BlockRow,
    CaseRow,
    JobRow,
    LockRow,
    SpeedResultRow,
    StudyJobRow,
    StudyRow,
    utcnow,
)
from solver.post.convergence import REFINEMENTS, governing_runs
from solver.post.envelope import train_and_speed

# --- cases and jobs --------------------------------------------------------------

def add_case(session: Session, document: dict, owner: str | None) -> CaseRow:
    row = CaseRow(document=document, name=document["name"], owner=owner, created_at=utcnow())
    session.add(row)
    session.flush()
    return row


def get_case(session: Session, case_id: str, owner: str | None) -> CaseRow | None:
    row = session.get(CaseRow, case_id)
    return row if row is not None and row.owner == owner else None


def add_job(session: Session, case_row: CaseRow, speeds: list[float], summary: dict, size: float,
            block_size: int, owner: str | None, idempotency_key: str | None = None,
            request_hash: str | None = None, trains: int = 1) -> JobRow:
    """The job and its blocks of ``block_size`` consecutive speed indices, all ``pending``.

    A job over ``trains`` trains (an envelope) has ``trains × len(speeds)`` speed indices: index
    ``k = t·S + j`` is train ``t`` at ``speeds[j]`` (S = ``len(speeds)``)."""
    total = trains * len(speeds)
    job = JobRow(case_id=case_row.id, owner=owner, owner_key=owner or "", status=QUEUED, speeds=speeds,
                 total=total, summary=summary, size=size, idempotency_key=idempotency_key,
                 request_hash=request_hash, created_at=utcnow())
    session.add(job)
    session.flush()
    for index, lo in enumerate(range(0, total, block_size)):
        session.add(BlockRow(job_id=job.id, index=index, lo=lo, hi=min(lo + block_size, total),
                             state=PENDING, attempts=0, sends=0))
    session.flush()
    return job


def by_idempotency_key(session: Session, table, owner: str | None, key: str):
    """The owner's row of ``table`` (JobRow, StudyRow) posted with this Idempotency-Key, or None."""
    return session.scalar(select(table).where(table.owner_key == (owner or ""), table.idempotency_key == key))


def get_owned(session: Session, table, row_id: str, owner: str | None):
    """The row of ``table`` with this id if ``owner`` owns it (another owner's row is not found)."""
    row = session.get(table, row_id)
    return row if row is not None and row.owner == owner else None


def list_jobs(session: Session, owner: str | None, limit: int, offset: int) -> tuple[list[JobRow], int]:
    """A page of the owner's jobs, newest first, and how many there are in all."""
    where = JobRow.owner.is_(None) if owner is None else JobRow.owner == owner
    rows = session.scalars(select(JobRow).where(where).order_by(JobRow.created_at.desc(), JobRow.id.desc())
                           .limit(limit).offset(offset)).all()
    return list(rows), session.scalar(select(func.count()).select_from(JobRow).where(where))


def count_active_jobs(session: Session, owner: str | None) -> int:
    """The owner's queued or running jobs, counted under :func:`lock_owner` in a write transaction: a job
    inserted in the same transaction after this count keeps the cap (no other submit of the owner runs
    between them)."""
    lock_owner(session, owner)
    return session.scalar(select(func.count()).select_from(JobRow)
                          .where(JobRow.owner == owner, JobRow.status.in_(ACTIVE)))


def lock_owner(session: Session, owner: str | None) -> None:
    """Serialise the owner's submits until the transaction ends.  PostgreSQL: a transaction-level advisory lock
    on the owner's hash; SQLite: nothing to do, a write transaction (``BEGIN IMMEDIATE``) already excludes
    every other writer."""
    if session.get_bind().dialect.name == "postgresql":
        key = int.from_bytes(hashlib.sha256(f"ttbi-owner:{owner}".encode()).digest()[:8], "big", signed=True)
        session.execute(select(func.pg_advisory_xact_lock(key)))


def progress(session: Session, job_ids: list[str]) -> dict[str, int]:
    """Stored speeds per job (of its sweep: a convergence check's solves are not counted)."""
    if not job_ids:
        return {}
    rows = session.execute(select(SpeedResultRow.job_id, func.count())
                           .join(JobRow, JobRow.id == SpeedResultRow.job_id)
                           .where(SpeedResultRow.job_id.in_(job_ids), SpeedResultRow.speed_index < JobRow.total)
                           .group_by(SpeedResultRow.job_id))
    counts = dict(rows.all())
    return {j: counts.get(j, 0) for j in job_ids}


def stored_by_train(session: Session, job: JobRow) -> list[dict[int, dict]]:
    """Per train of the job (one unless it is an envelope over trains) its stored results by speed position
    ``j`` (the speed ``job.speeds[j]``)."""
    rows = session.execute(select(SpeedResultRow.speed_index, SpeedResultRow.result)
                           .where(SpeedResultRow.job_id == job.id, SpeedResultRow.speed_index < job.total)
                           .order_by(SpeedResultRow.speed_index))
    out: list[dict[int, dict]] = [{} for _ in range(job.total // len(job.speeds))]
    for k, result in rows.all():
        t, j = train_and_speed(k, len(job.speeds))
        out[t][j] = result
    return out


def set_status(session: Session, job_id: str, status: str, error: str | None = None) -> bool:
    """Move an active job to ``status``; False when it was already final (terminal states are final)."""
    values = {"status": status}
    if status == RUNNING:
        values["started_at"] = utcnow()
        where = JobRow.status == QUEUED
    else:
        values["finished_at"] = utcnow()
        values["error"] = error
        where = JobRow.status.in_(ACTIVE)
    done = session.execute(update(JobRow).where(JobRow.id == job_id, where).values(**values)).rowcount == 1
    if done and status in (FAILED, CANCELLED):
        session.execute(update(BlockRow).where(BlockRow.job_id == job_id, BlockRow.state.in_((PENDING, SENT)))
                        .values(state=CANCELLED))
    return done


def finish_if_complete(session: Session, job_id: str) -> bool:
    """Mark the job succeeded once every speed is stored (decided from the store, not from messages).  A job
    whose case asks for a convergence check gets its convergence blocks once its sweep is stored
    (:func:`add_convergence_blocks`), and succeeds once their solves are stored too."""
    job = session.get(JobRow, job_id, options=[defer(JobRow.summary)])  # the summary read only when needed
    if job is None or job.status not in ACTIVE:
        return False
    if progress(session, [job_id])[job_id] < job.total:
        return False
    if CONVERGENCE in job.summary:
        if job.summary[CONVERGENCE].get("runs") is None:
            # one transaction plans them: the job's row locked (PostgreSQL; SQLite's write transaction excludes
            # every other writer already) and read again
            session.execute(select(JobRow.id).where(JobRow.id == job_id).with_for_update())
            session.refresh(job)
            if job.summary[CONVERGENCE].get("runs") is None:
                add_convergence_blocks(session, job)
        wanted = len(REFINEMENTS) * len(job.summary[CONVERGENCE]["runs"])
        stored = session.scalar(select(func.count()).select_from(SpeedResultRow).where(
            SpeedResultRow.job_id == job_id, SpeedResultRow.speed_index >= job.total))
        if stored < wanted:
            return False
    return set_status(session, job_id, SUCCEEDED)


# --- the convergence check --------------------------------------------------------
#
# A job whose case asks for a convergence check (``analysis.convergence_check``) has ``summary["convergence"]``:
# ``{"runs": None}`` until its sweep is stored, then ``{"runs": [[t, j], ...]}``, the governing runs
# (:func:`solver.post.convergence.governing_runs`).  Its solves have the speed indices k = total + 2g + r after
# the sweep's: run g of ``runs`` in the refinement r of :data:`solver.post.convergence.REFINEMENTS`.

CONVERGENCE = "convergence"


def add_convergence_blocks(session: Session, job: JobRow) -> None:
    """The governing runs of the job's stored sweep, kept in its summary, and the blocks that solve them
    (``pending``: the reaper sends them)."""
    case = cache.stored_case(job.case_id, lambda: session.get(CaseRow, job.case_id).document)
    by_run = {(t, j): r for t, results in enumerate(stored_by_train(session, job)) for j, r in results.items()}
    runs = governing_runs(case, by_run)
    job.summary = {**job.summary, CONVERGENCE: {"runs": [list(run) for run in runs]}}
    first = session.scalar(select(func.coalesce(func.max(BlockRow.index), -1)).where(BlockRow.job_id == job.id)) + 1
    solves = len(REFINEMENTS) * len(runs)
    # a refined solve costs about twice a speed of the sweep: blocks of half the sweep's
    size = (session.scalar(select(func.max(BlockRow.hi - BlockRow.lo)).where(BlockRow.job_id == job.id)) + 1) // 2
    for n, lo in enumerate(range(job.total, job.total + solves, size)):
        session.add(BlockRow(job_id=job.id, index=first + n, lo=lo, hi=min(lo + size, job.total + solves),
                             state=PENDING, attempts=0, sends=0))
    session.flush()


def convergence_solve(job: JobRow, k: int) -> tuple[int, int, str]:
    """(train, speed position, refinement) of the convergence solve with speed index ``k`` ≥ ``job.total``."""
    g, r = divmod(k - job.total, len(REFINEMENTS))
    t, j = job.summary[CONVERGENCE]["runs"][g]
    return t, j, list(REFINEMENTS)[r]


def stored_refined(session: Session, job: JobRow) -> dict[str, dict[tuple[int, int], dict]]:
    """The job's stored convergence solves: per refinement, by run (train, speed position)."""
    out: dict[str, dict[tuple[int, int], dict]] = {name: {} for name in REFINEMENTS}
    if (job.summary.get(CONVERGENCE) or {}).get("runs") is None:
        return out
    rows = session.execute(select(SpeedResultRow.speed_index, SpeedResultRow.result)
                           .where(SpeedResultRow.job_id == job.id, SpeedResultRow.speed_index >= job.total))
    for k, result in rows.all():
        t, j, name = convergence_solve(job, k)
        out[name][(t, j)] = result
    return out


# --- studies ----------------------------------------------------------------------

def add_study(session: Session, document: dict, owner: str | None, jobs: list[tuple[int, str, str]],
              idempotency_key: str | None = None, request_hash: str | None = None) -> StudyRow:
    """The study and its (variation index, label, job id) links."""
    row = StudyRow(document=document, name=document["name"], owner=owner, owner_key=owner or "",
                   idempotency_key=idempotency_key, request_hash=request_hash, created_at=utcnow())
    session.add(row)
    session.flush()
    for index, label, job_id in jobs:
        session.add(StudyJobRow(study_id=row.id, index=index, label=label, job_id=job_id))
    session.flush()
    return row


def study_jobs(session: Session, study_ids: list[str]) -> dict[str, list[tuple[StudyJobRow, JobRow]]]:
    """Per study its (link, job) pairs in variation order."""
    out: dict[str, list] = {s: [] for s in study_ids}
    rows = session.execute(select(StudyJobRow, JobRow).join(JobRow, JobRow.id == StudyJobRow.job_id)
                           .where(StudyJobRow.study_id.in_(study_ids)).order_by(StudyJobRow.index))
    for link, job in rows:
        out[link.study_id].append((link, job))
    return out


def list_studies(session: Session, owner: str | None, limit: int, offset: int) -> tuple[list[StudyRow], int]:
    """A page of the owner's studies, newest first, and how many there are in all."""
    where = StudyRow.owner.is_(None) if owner is None else StudyRow.owner == owner
    rows = session.scalars(select(StudyRow).where(where).order_by(StudyRow.created_at.desc(), StudyRow.id.desc())
                           .limit(limit).offset(offset)).all()
    return list(rows), session.scalar(select(func.count()).select_from(StudyRow).where(where))


# --- sending ---------------------------------------------------------------------

def mark_sent(session: Session, block_ids: list[int]) -> None:
    if not block_ids:
        return
    session.execute(update(BlockRow).where(BlockRow.id.in_(block_ids)).values(
        sent_at=utcnow(), sends=BlockRow.sends + 1,
        state=case((BlockRow.state == PENDING, SENT), else_=BlockRow.state)))


def unsent_blocks(session: Session, job_id: str) -> list[int]:
    return list(session.scalars(select(BlockRow.id).where(BlockRow.job_id == job_id, BlockRow.state == PENDING)
                                .order_by(BlockRow.index)))


# --- the lease of a block --------------------------------------------------------

class Todo(NamedTuple):
    """A speed of a block still to solve: the job's speed index, the train that runs (0 unless the job is an
    envelope over trains), the speed [m/s] and, for a solve of the convergence check, the refinement (a key of
    :data:`solver.post.convergence.REFINEMENTS`)."""

    index: int
    train: int
    speed: float
    refinement: str | None = None


@dataclass(frozen=True)
class Claim:
    """A block leased to one delivery: what to solve."""

    block_id: int
    index: int
    job_id: str
    case_id: str
    todo: list[Todo]  # the block's speeds not stored yet
    attempts: int


def block_label(block: BlockRow, job: JobRow) -> str:
    """``block 3 (speeds 58 to 72 m/s)``; of a job over several trains, the speeds of each train in the block:
    ``block 3 (HSLM-A1 at speeds 96 to 98 m/s, HSLM-A2 at speeds 90 to 94 m/s)``."""
    if block.lo >= job.total:
        return f"block {block.index} (convergence check)"
    speeds: dict[int, list[float]] = {}
    for k in range(block.lo, block.hi):
        t, j = train_and_speed(k, len(job.speeds))
        speeds.setdefault(t, []).append(job.speeds[j])
    ranges = {t: f"speeds {v[0]:g} to {v[-1]:g} m/s" for t, v in speeds.items()}
    if "per_train" not in job.summary:
        return f"block {block.index} ({ranges[0]})"
    names = [train["name"] for train in job.summary["per_train"]]
    return f"block {block.index} (" + ", ".join(f"{names[t]} at {r}" for t, r in ranges.items()) + ")"


def claim_block(session: Session, block_id: int, task_id: str, owner: str, settings: Settings) -> Claim | str:
    """Lease the block to this delivery, or say why not.

    A delivery may take a block that is pending or sent, one whose lease has
    expired, or one leased under its own task id (the same message delivered
    again after its worker process died).  A block started ``max_attempts``
    times without finishing fails its job.
    """
    block = session.get(BlockRow, block_id)
    if block is None:
        return "unknown block"
    job = session.get(JobRow, block.job_id, options=[defer(JobRow.summary)])  # its summary only to give up
    if job.status not in ACTIVE:
        return f"job is {job.status}"
    now = utcnow()
    expired = now - timedelta(seconds=settings.lease_seconds)
    claimable = or_(BlockRow.state.in_((PENDING, SENT)),
                    and_(BlockRow.state == RUNNING, or_(BlockRow.task_id == task_id, BlockRow.heartbeat_at < expired)))
    if not session.scalar(select(func.count()).select_from(BlockRow).where(BlockRow.id == block_id, claimable)):
        return f"block is {block.state} under another delivery"
    if block.attempts >= settings.max_attempts:
        give_up(session, block, job)
        return "too many attempts"
    taken = session.execute(
        update(BlockRow).where(BlockRow.id == block_id, claimable)
        .values(state=RUNNING, task_id=task_id, owner=owner, leased_at=now, heartbeat_at=now,
                attempts=BlockRow.attempts + 1)
        .execution_options(synchronize_session=False)).rowcount
    if taken != 1:
        return "block taken by another delivery"
    set_status(session, job.id, RUNNING)
    stored = set(session.scalars(select(SpeedResultRow.speed_index).where(
        SpeedResultRow.job_id == job.id, SpeedResultRow.speed_index >= block.lo,
        SpeedResultRow.speed_index < block.hi)))
    todo = []
    for k in range(block.lo, block.hi):
        if k in stored:
            continue
        if k < job.total:
            t, j = train_and_speed(k, len(job.speeds))
            todo.append(Todo(k, t, job.speeds[j]))
        else:
            t, j, refinement = convergence_solve(job, k)
            todo.append(Todo(k, t, job.speeds[j], refinement))
    return Claim(block_id, block.index, job.id, job.case_id, todo, block.attempts + 1)


def give_up(session: Session, block: BlockRow, job: JobRow) -> None:
    """The block has used its attempts: it and its job fail, with the reason."""
    reason = (f"{block_label(block, job)} was started {block.attempts} times without finishing: "
              f"its worker process stopped each time (killed, out of memory, or lost)")
    block.state, block.error = FAILED, reason
    set_status(session, job.id, FAILED, reason)


def _holds_lease(block_id: int, task_id: str):
    return and_(BlockRow.id == block_id, BlockRow.state == RUNNING, BlockRow.task_id == task_id)


def _insert(session: Session, table):
    """The backend's INSERT, which has ON CONFLICT (SQLite and PostgreSQL)."""
    return {"sqlite": sqlite, "postgresql": postgresql}[session.get_bind().dialect.name].insert(table)


class Finished(NamedTuple):
    """A speed a block has solved, to store: the job's speed index, the speed [m/s] and its result."""

    index: int
    speed: float
    result: dict


def upsert_speeds(session: Session, job_id: str, finished: list[Finished]) -> None:
    """Insert or overwrite the results of these speeds, in one statement run over their rows: keyed by (job,
    speed index), never duplicated."""
    if not finished:
        return
    stmt = _insert(session, SpeedResultRow.__table__)
    stmt = stmt.on_conflict_do_update(index_elements=["job_id", "speed_index"],
                                      set_={k: stmt.excluded[k] for k in ("speed", "result", "stored_at")})
    now = utcnow()
    session.execute(stmt, [{"job_id": job_id, "speed_index": f.index, "speed": f.speed, "result": f.result,
                            "stored_at": now} for f in finished])


def job_active(session: Session, job_id: str) -> bool:
    return session.scalar(select(JobRow.status).where(JobRow.id == job_id)) in ACTIVE


def record_speeds(session: Session, claim: Claim, task_id: str, finished: list[Finished]) -> bool:
    """Store these speeds and renew the lease; False when the block should stop: the job is no longer active
    (the block is then ``cancelled``, if this delivery still holds it), or the lease went to another delivery."""
    if not job_active(session, claim.job_id):
        session.execute(update(BlockRow).where(_holds_lease(claim.block_id, task_id)).values(state=CANCELLED))
        return False
    renewed = session.execute(update(BlockRow).where(_holds_lease(claim.block_id, task_id))
                              .values(heartbeat_at=utcnow())).rowcount == 1
    if renewed:
        upsert_speeds(session, claim.job_id, finished)
    return renewed


def finish_block(session: Session, claim: Claim, task_id: str) -> None:
    session.execute(update(BlockRow).where(_holds_lease(claim.block_id, task_id)).values(state=DONE))
    finish_if_complete(session, claim.job_id)


def fail_block(session: Session, claim: Claim, task_id: str, reason: str) -> None:
    session.execute(update(BlockRow).where(_holds_lease(claim.block_id, task_id)).values(state=FAILED, error=reason))
    set_status(session, claim.job_id, FAILED, reason)


# --- the reaper ------------------------------------------------------------------

def acquire_lock(session: Session, name: str, holder: str, ttl: float) -> bool:
    """Take (or keep) the named lease for ``ttl`` seconds; False while another holder has it."""
    now = utcnow()
    if session.get(LockRow, name) is None:
        session.execute(_insert(session, LockRow).values(name=name, holder=holder, expires_at=now)
                        .on_conflict_do_nothing(index_elements=["name"]))
    return session.execute(update(LockRow).where(LockRow.name == name, or_(LockRow.expires_at < now,
                                                                          LockRow.holder == holder))
                           .values(holder=holder, expires_at=now + timedelta(seconds=ttl))).rowcount == 1


def reap(session: Session, settings: Settings, now: datetime | None = None) -> list[int]:
    """Find the blocks to send again; fail the jobs whose blocks keep dying; finish complete jobs.

    Returns the ids of blocks to send: pending ones (never delivered) and
    expired leases (their worker died), sent ones not started for a while
    (their message was lost, e.g. by a Redis restart; the wait doubles with
    every send).
    """
    now = now or utcnow()
    active = select(JobRow.id).where(JobRow.status.in_(ACTIVE))
    expired = session.scalars(select(BlockRow).where(
        BlockRow.state == RUNNING, BlockRow.job_id.in_(active),
        BlockRow.heartbeat_at < now - timedelta(seconds=settings.lease_seconds))).all()
    for block in expired:
        job = session.get(JobRow, block.job_id)
        if block.attempts >= settings.max_attempts:
            give_up(session, block, job)
        else:
            block.state, block.sent_at = PENDING, None
    session.flush()
    for job_id in session.scalars(active):
        finish_if_complete(session, job_id)
    grace = now - timedelta(seconds=min(2.0, settings.reaper_interval))
    due = []
    rows = session.execute(select(BlockRow.id, BlockRow.state, BlockRow.sent_at, BlockRow.sends, JobRow.created_at)
                           .join(JobRow, JobRow.id == BlockRow.job_id)
                           .where(BlockRow.state.in_((PENDING, SENT)), JobRow.status.in_(ACTIVE)))
    for block_id, state, sent_at, sends, created_at in rows:
        if state == PENDING:  # never sent (broker down at POST), or its lease expired: the API may send it first
            if created_at < grace:
                due.append(block_id)
        elif sent_at < now - timedelta(seconds=settings.resend_after_seconds * 2 ** min(sends - 1, 10)):
            due.append(block_id)
    return due
