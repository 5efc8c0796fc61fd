"""The body of a block task, a plain function that tests call without a broker.

A block leases itself in the store (:func:`app.core.store.claim_block`),
checks the job's status at the start and between speeds, stores every speed
as it finishes (an upsert that also renews the lease), and marks itself done;
the job succeeds once every speed is stored.  A solve that raises fails the
job at once with the reason; errors of the store propagate, so the lease runs
out and the reaper sends the block again (a bounded number of times).
"""

from __future__ import annotations

import logging
import os
import socket
from collections import OrderedDict
from typing import Callable

import solver
from app.core import store
from app.core.config import Settings
from app.core.db import CaseRow, session_scope
from solver.case import train_cases

log = logging.getLogger(__name__)

MODEL_CACHE_SIZE = 8
_models: OrderedDict[tuple[str, int], tuple[solver.Case, solver.Model]] = OrderedDict()


def forget_models() -> None:
    _models.clear()


def model_for(settings: Settings, case_id: str, train: int = 0) -> solver.Model:
    """The speed-independent model of a stored case, built once per process; of a case with several
    trains, the model of its ``train``-th one (:func:`solver.case.train_cases`)."""
    key = (case_id, train)
    if key not in _models:
        with session_scope(settings) as session:
            document = session.get(CaseRow, case_id).document
        case = solver.parse_case(document)
        if case.several_trains:
            case = train_cases(case)[train][1]
        _models[key] = (case, solver.build_model(case))
        while len(_models) > MODEL_CACHE_SIZE:
            _models.popitem(last=False)
    _models.move_to_end(key)
    return _models[key][1]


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
    with session_scope(settings, write=True) as session:
        claim = store.claim_block(session, block_id, task_id, owner_name(), settings)
    if isinstance(claim, str):
        log.info("block %s not run: %s", block_id, claim)
        return f"skipped: {claim}"
    label = f"block {claim.index} of job {claim.job_id}"
    for speed_index, speed in claim.todo:
        try:
            model = model_for(settings, claim.case_id, speed_index // claim.n_speeds)
            result = solve(model, speed)
        except (Exception, *stop_errors) as exc:  # a failed solve fails the job, with the reason
            reason = f"the solver failed at {speed:g} m/s: {type(exc).__name__}: {exc}"
            if isinstance(exc, stop_errors):
                reason = f"{label} exceeded the time limit of {settings.task_time_limit:g} s at {speed:g} m/s"
            with session_scope(settings, write=True) as session:
                store.fail_block(session, claim, task_id, reason)
            log.warning("%s failed: %s", label, reason)
            return "failed"
        with session_scope(settings, write=True) as session:
            if not store.record_speed(session, claim, task_id, speed_index, speed, result):
                log.info("%s stopped: the job is no longer active or the lease was lost", label)
                return "stopped"
    with session_scope(settings, write=True) as session:
        store.finish_block(session, claim, task_id)
    return "done"
