"""The block task as a plain function (testable without a broker).

A block leases itself in the store (:func:`app.core.store.claim_block`),
checks the job's status at the start, solves its speeds one by one and stores the finished ones in one
short transaction (upserts that also check the job's status and renew the lease) once
``TTBI_STORE_INTERVAL`` seconds have passed since it last stored, and at its end together with marking
itself done; the job succeeds once every speed is stored.  (One transaction per speed cost more than the
speeds of a cheap job, e.g. 1 ms on the modal path, themselves.)  A solve that raises fails the
job at once with the reason; errors of the store propagate, so the lease runs
out and the reaper sends the block again (a bounded number of times).  A store transaction that fails on its
connection (a PostgreSQL restart, connections terminated) is tried again on a fresh one for a while
(:func:`app.core.db.transact`), so a blip delays the block by about its length.

Models come from the process's model cache (:func:`app.core.cache.model_of`).
"""

from __future__ import annotations

import logging
import os
import socket
import time
from collections.abc import Callable

import solver
from app.core import cache, store
from app.core.config import Settings
from app.core.db import CaseRow, transact
from app.core.store import Claim, Finished
from solver.case import train_cases
from solver.post.convergence import convergence_cases

log = logging.getLogger(__name__)


def model_for(settings: Settings, case_id: str, train: int, refinement: str | None = None) -> solver.Model:
    """The speed-independent model of a stored case; of a case with several trains, the model of its
    ``train``-th one (:func:`solver.case.train_cases`); for a solve of the convergence check, of that train's
    case refined by ``refinement`` (:func:`solver.post.convergence.convergence_cases`)."""
    case = cache.stored_case(case_id, lambda: transact(settings, lambda s: s.get(CaseRow, case_id).document,
                                                       write=False))
    if refinement is not None:
        return cache.model_of(convergence_cases(case)[refinement][train])
    return cache.model_of(train_cases(case)[train][1])


def owner_name() -> str:
    """Where a block runs: ``host:pid`` of this (pool) process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def run_block(settings: Settings, block_id: int, task_id: str,
              solve: Callable[[solver.Model, float], dict] = solver.solve_speed,
              stop_errors: tuple[type[BaseException], ...] = ()) -> str:
    """Run one block; returns what happened (for the log).

    ``stop_errors`` are exceptions that mean the block ran out of time (Celery's
    soft time limit): the job fails with that reason.
    """
    claim = transact(settings, store.claim_block, block_id, task_id, owner_name(), settings)
    if isinstance(claim, str):
        log.info("block %s not run: %s", block_id, claim)
        return f"skipped: {claim}"
    label = f"block {claim.index} of job {claim.job_id}"
    finished: list[Finished] = []
    models: dict[tuple[int, str | None], solver.Model] = {}  # by (train, refinement): the cache hashes the case
    stored_at = time.monotonic()
    for n, (speed_index, train, speed, refinement) in enumerate(claim.todo):
        try:
            if (train, refinement) not in models:
                models[train, refinement] = model_for(settings, claim.case_id, train, refinement)
            result = solve(models[train, refinement], speed)
        except (Exception, *stop_errors) as exc:  # a failed solve fails the job, with the reason
            reason = f"the solver failed at {speed:g} m/s: {type(exc).__name__}: {exc}"
            if _caused_by(exc, stop_errors):
                reason = f"{label} exceeded the time limit of {settings.task_time_limit:g} s at {speed:g} m/s"
            transact(settings, _store_and_fail, claim, task_id, finished, reason)
            log.warning("%s failed: %s", label, reason)
            return "failed"
        finished.append(Finished(speed_index, speed, result))
        if n + 1 < len(claim.todo) and time.monotonic() - stored_at >= settings.store_interval:
            if not transact(settings, _store, claim, task_id, finished, False):
                return _stopped(label)
            finished, stored_at = [], time.monotonic()
    if not transact(settings, _store, claim, task_id, finished, True):
        return _stopped(label)
    return "done"


def _store(session, claim: Claim, task_id: str, finished: list[Finished], last: bool) -> bool:
    """Store the finished speeds and, after the ``last`` ones, mark the block done, in one transaction (False:
    the block should stop)."""
    if not store.record_speeds(session, claim, task_id, finished):
        return False
    if last:
        store.finish_block(session, claim, task_id)
    return True


def _caused_by(exc: BaseException | None, errors: tuple[type[BaseException], ...]) -> bool:
    """Whether ``exc`` or an exception in its chain is one of ``errors``: a soft time limit that strikes while a
    numba kernel returns surfaces as a SystemError whose cause is Celery's SoftTimeLimitExceeded."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, errors):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _stopped(label: str) -> str:
    log.info("%s stopped: the job is no longer active or the lease was lost", label)
    return "stopped"


def _store_and_fail(session, claim: Claim, task_id: str, finished: list[Finished], reason: str) -> None:
    """The speeds solved before the failure stored, then the block and its job failed with ``reason``."""
    store.record_speeds(session, claim, task_id, finished)
    store.fail_block(session, claim, task_id, reason)
