"""The time history of one speed of a job, computed on demand.

The job's stored case is solved again at that one speed
(:func:`solver.solve_history`) and the monitors' series are returned: time
[s], deck (and rail) displacement [m], acceleration [m/s^2] and bending moment
[N m], car-body displacement and acceleration, and the smallest and largest
wheel–rail contact force over the wheels on the track [N].

The series are those of the case's monitors.  A case that monitors no bridge
point gets the midpoint of every span, and one that monitors no car body
(vehicle models ``full`` and ``half``) gets the leading and trailing car
bodies' CG, as the default monitors (docs/case-reference.md, `monitors`); these come back
with ``"added": true``.  Measuring more points does not change the solution.

Solving takes from milliseconds (the verification case) to seconds: one
history is computed at a time per API process, and the last few are kept
(the model in the shared cache, :func:`app.core.cache.model_of`); identical
requests at once compute it once, and each computation is logged.

A job over several trains (an envelope) needs ``train=<name>`` (a name of its
results' ``envelope.trains``): the history is that train's; without it, 422.
"""

from __future__ import annotations

import logging
import math
import threading
import time

import numpy as np

import solver
from app.core import cache, store
from app.core.config import Settings
from app.core.db import session_scope
from app.service import figures
from app.service.errors import Refused
from app.service.jobs import job_or_404
from solver.case import BridgeMonitor, VehicleMonitor, train_cases
from solver.case.size import size_of_case
from solver.model import default_monitors, monitor_specs
from solver.post.measure import peak_samples
from solver.sweep import extremes_or_none, time_grid

SCHEMA = "ttbi.history/1"
UNITS = {"time": "s", "displacement": "m", "acceleration": "m/s^2", "moment": "N m", "contact": "N"}
DEFAULT_MAX_POINTS = 5000

log = logging.getLogger(__name__)
_histories = cache.LRU(16)
_solving = threading.Lock()


def history_case(case: solver.Case) -> tuple[solver.Case, set[str]]:
    """The case with the monitors a time history needs, and the names of those added: some deck
    point and, for vehicles with a car body, some car body (the defaults of docs/case-reference.md
    where the case monitors none)."""
    monitors = monitor_specs(case)
    names = {m.name for m in monitors}
    extra = []
    for kind in (BridgeMonitor, VehicleMonitor):
        if not any(isinstance(m, kind) for m in monitors):
            extra += [d for d in default_monitors(case) if isinstance(d, kind) and d.name not in names]
    if case.single_train.n_vehicles == 1:  # the leading car is also the trailing one
        extra = [m for m in extra if m.name != "car_last_cg"]
    return case.model_copy(update={"monitors": monitors + extra}), {m.name for m in extra}


def _series(values: np.ndarray, stride: int) -> list[float | None]:
    """Every ``stride``-th sample to 7 significant digits, with null for what is not a finite
    number (JSON has no NaN)."""
    picked = np.asarray(values, dtype=float)[::stride]
    return [float(f"{v:.7g}") if math.isfinite(v) else None for v in picked.tolist()]


def _extremes(values: np.ndarray) -> dict:
    """:func:`solver.sweep.extremes_or_none` of the finite samples."""
    finite = np.asarray(values, dtype=float)
    return extremes_or_none(finite[np.isfinite(finite)])


def history_document(case: solver.Case, speed: float, max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """The time history of ``case`` at ``speed`` [m/s] as a JSON-ready dict: every series at most
    ``max_points`` samples long (every ``stride``-th step), ``extremes`` over all steps."""
    case, added = history_case(case)
    model = cache.model_of(case)
    m = solver.solve_history(model, speed)
    n = len(m.time)
    stride = max(1, math.ceil(n / max_points))
    monitors = {}
    for point in model.monitors:
        series = m.monitors[point.name]
        entry: dict = {"on": point.on}
        if point.on == "vehicle":
            entry.update(vehicle=point.vehicle, point=point.point)
        else:
            entry.update(x=point.x, **({"bridge": point.bridge} if point.on == "bridge" else {}))
        entry["added"] = point.name in added
        for quantity in ("displacement", "acceleration", "moment"):
            if quantity in series:
                entry[quantity] = _series(series[quantity], stride)
        entry["extremes"] = {q: _extremes(peak_samples(series, m.crossings, point.name, q)) for q in series}
        monitors[point.name] = entry
    contact = np.asarray(m.contact, dtype=float)  # (time, wheel), NaN off the track
    finite = np.isfinite(contact)
    on_track = finite.any(axis=1)
    c_min = np.where(on_track, np.where(finite, contact, np.inf).min(axis=1), np.nan)
    c_max = np.where(on_track, np.where(finite, contact, -np.inf).max(axis=1), np.nan)
    grid = time_grid(model, speed)
    return {"schema": SCHEMA, "case_name": case.name, "speed": speed, "dt": grid.dt, "time_steps": grid.n_total,
            "samples": len(range(0, n, stride)), "stride": stride, "units": UNITS,
            "time": _series(m.time, stride), "monitors": monitors,
            "contact": {"min": _series(c_min, stride), "max": _series(c_max, stride),
                        "extremes": {"min": _extremes(c_min)["min"], "max": _extremes(c_max)["max"]}}}


def job_speed(speeds: list[float], speed: float) -> float:
    """The job's speed equal to ``speed`` (to a relative 1e-9), or a CaseError naming the speeds it has."""
    for v in speeds:
        if math.isclose(v, speed, rel_tol=1e-9, abs_tol=1e-12):
            return v
    listed = ", ".join(f"{v:g}" for v in speeds[:12]) + (", …" if len(speeds) > 12 else "")
    raise solver.CaseError([{"loc": ["query", "speed"], "path": "$.query.speed",
                             "msg": f"{speed:g} m/s is not a speed of this job ({listed} m/s)"}])


def job_train(case: solver.Case, train: str | None) -> tuple[solver.Case, str | None]:
    """The single-train case of the history: of a case with several trains, the one named ``train``
    (required); else the case itself (``train`` not allowed)."""
    if not case.several_trains:
        if train is not None:
            raise solver.CaseError([{"loc": ["query", "train"], "path": "$.query.train",
                                     "msg": "this job runs one train: leave out train"}])
        return case, None
    subs = dict(train_cases(case))
    if train not in subs:
        names = ", ".join(subs)
        raise solver.CaseError([{"loc": ["query", "train"], "path": "$.query.train",
                                 "msg": (f"{train!r} is not a train of this job" if train is not None else
                                         "this job is an envelope over several trains: give train=<name>")
                                 + f" (its trains: {names})"}])
    return subs[train], train


def history(settings: Settings, job_id: str, speed: float, owner: str | None, max_points: int = DEFAULT_MAX_POINTS,
            train: str | None = None) -> dict:
    """The time history of the owner's job at ``speed`` (one of its speeds; the job need not have reached it),
    of the train named ``train`` for a job over several trains."""
    with session_scope(settings) as session:  # short: the solve below runs outside the transaction
        job = job_or_404(session, job_id, owner)
        v = job_speed(job.speeds, speed)
        row = store.get_case(session, job.case_id, owner)
        case_id, document = row.id, row.document
    case, train = job_train(cache.stored_case(case_id, lambda: document), train)
    refuse_over_memory(case, v, settings)
    key = f"{case_id}:{train}:{v!r}:{max_points}"
    out = {"job_id": job_id, **({"train": train} if train is not None else {})}
    return {**out, **(_histories.peek(key) or _compute_once(key, case, v, max_points, job_id))}


def _compute_once(key: str, case: solver.Case, speed: float, max_points: int, job_id: str) -> dict:
    """The history of ``key``, computed by one request at a time: a request that waited for the lock looks in
    the cache again (the request before it may have computed this very history), and the one that computes it
    keeps it before it lets the next one in.  Each computation is logged."""
    with _solving:
        kept = _histories.peek(key)
        if kept is None:
            start = time.monotonic()
            kept = _histories.get(key, lambda: history_document(case, speed, max_points))
            log.info("computed the time history of job %s at %g m/s in %.2f s", job_id, speed,
                     time.monotonic() - start)
        return kept


def refuse_over_memory(case: solver.Case, speed: float, settings: Settings) -> None:
    """A CaseError (422) when solving ``case`` at ``speed`` here would need more than TTBI_MAX_MEMORY_BYTES
    (the state history of every DOF at every step, :func:`solver.case.size.size_of_case`)."""
    size = size_of_case(case, [speed])
    if size.memory[0] > settings.max_memory_bytes:
        raise solver.CaseError([{"loc": ["query", "speed"], "path": "$.query.speed", "msg": (
            f"the time history at {speed:g} m/s needs about {size.memory[0] / 1e9:.3g} GB ({size.n_dof} DOF × "
            f"{size.steps[0]} time steps: the case's analysis.time_steps), above the limit of "
            f"{settings.max_memory_bytes / 1e9:.3g} GB (TTBI_MAX_MEMORY_BYTES)")}])


def panel_plot(settings: Settings, job_id: str, panel: str, fmt: str, speed: float, owner: str | None,
               train: str | None = None) -> bytes:
    """One panel of the time history at ``speed`` (:data:`app.service.figures.PANELS`)."""
    if panel not in figures.PANELS:
        raise Refused(404, f"Plot not found; the panels are: {', '.join(figures.PANELS)}")
    h = history(settings, job_id, speed, owner, DEFAULT_MAX_POINTS, train)
    return figures.render(lambda: figures.PANELS[panel].plot(h), fmt)
