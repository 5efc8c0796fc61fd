"""``GET /v1/jobs/{id}/history?speed=V``: the time history of one speed of a job, computed on demand.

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
history is computed at a time per API process, and the last few are kept.

A job over several trains (an envelope) needs ``train=<name>`` (a name of its
results' ``envelope.trains``): the history is that train's; without it, 422.

``GET /v1/jobs/{id}/history/{panel}.png|.svg?speed=V`` draws one panel of it
(:data:`PANELS`), in the units the dashboard shows (mm, m/s², kN).
"""

from __future__ import annotations

import math
import textwrap
import threading
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import JSONResponse, Response
from matplotlib.figure import Figure

import solver
from app import service
from app.api.deps import OwnerDep, SettingsDep
from app.api.routes.jobs import job_or_404
from app.api.routes.results import MEDIA
from app.core import store
from app.core.db import session_scope
from app.models import ErrorPublic
from solver.post import plots
from solver.case import BridgeMonitor, VehicleMonitor, train_cases
from solver.model import default_monitors
from solver.sweep import time_grid

router = APIRouter(prefix="/v1/jobs", tags=["results"])

SCHEMA = "ttbi.history/1"
UNITS = {"time": "s", "displacement": "m", "acceleration": "m/s^2", "moment": "N m", "contact": "N"}
DEFAULT_MAX_POINTS = 5000

_models = service.LRU(4)
_histories = service.LRU(16)
_solving = threading.Lock()


def history_case(case: solver.Case) -> tuple[solver.Case, set[str]]:
    """The case with the monitors a time history needs, and the names of those added: some deck
    point and, for vehicles with a car body, some car body (the defaults of docs/case-reference.md
    where the case monitors none)."""
    monitors = list(case.monitors or default_monitors(case))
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
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return {"max": float(finite.max()), "min": float(finite.min())} if finite.size else {"max": None, "min": None}


def history_document(case: solver.Case, speed: float, max_points: int = DEFAULT_MAX_POINTS) -> dict:
    """The time history of ``case`` at ``speed`` [m/s] as a JSON-ready dict: every series at most
    ``max_points`` samples long (every ``stride``-th step), ``extremes`` over all steps."""
    case, added = history_case(case)
    key = service.canonical_hash(case.model_dump(mode="json"))
    model = _models.get(key, lambda: solver.build_model(case))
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
        entry["extremes"] = {q: _extremes(v) for q, v in series.items()}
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


Speed = Annotated[float, Query(gt=0, description="One of the job's speeds [m/s]")]
MaxPoints = Annotated[int, Query(ge=100, le=200_000, description="Samples per series at most")]
Train = Annotated[str | None, Query(max_length=200, description="Of a job over several trains (an envelope): "
                                                               "the train, by its name in the results' envelope.trains")]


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


def _history(job_id: str, speed: float, max_points: int, settings, owner: str | None,
             train: str | None = None) -> dict:
    with session_scope(settings) as session:  # short: the solve below runs outside the transaction
        job = job_or_404(session, job_id, owner)
        v = job_speed(job.speeds, speed)
        row = store.get_case(session, job.case_id, owner)
        case_id, document = row.id, row.document
    case, train = job_train(service.case_of(case_id, document), train)

    def compute() -> dict:
        with _solving:
            return history_document(case, v, max_points)

    out = {"job_id": job_id, **({"train": train} if train is not None else {})}
    return {**out, **_histories.get(f"{case_id}:{train}:{v!r}:{max_points}", compute)}


@router.get("/{job_id}/history", responses={200: {"description": "The time history at one speed"},
                                           404: {"model": ErrorPublic}, 422: {"model": ErrorPublic}})
def read_history(job_id: str, settings: SettingsDep, owner: OwnerDep, speed: Speed,
                 max_points: MaxPoints = DEFAULT_MAX_POINTS, train: Train = None) -> JSONResponse:
    """Time history of one of the job's speeds (computed now; the job need not have reached it); of a job
    over several trains, of the train named ``train``."""
    return JSONResponse(_history(job_id, speed, max_points, settings, owner, train))


#: panel -> (title, monitors on, quantity, scale, axis label); "contact" is the wheels' min and max
PANELS = {
    "deck-displacement": ("Deck (and rail) displacement", ("bridge", "rail"), "displacement", 1e3,
                          "displacement [mm] (downward +)"),
    "deck-acceleration": ("Deck (and rail) acceleration", ("bridge", "rail"), "acceleration", 1.0,
                          "acceleration [m/s²]"),
    "car-acceleration": ("Car-body acceleration", ("vehicle",), "acceleration", 1.0, "acceleration [m/s²]"),
    "contact": ("Wheel–rail contact force over the wheels on the track", (), "contact", 1e-3, "contact force [kN]"),
}


def _values(values: list) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def plot_history(h: dict, panel: str) -> Figure:
    """One panel of a time history document (:data:`PANELS`) on a new figure."""
    title, kinds, quantity, scale, ylabel = PANELS[panel]
    fig = Figure(figsize=plots.FIGSIZE, layout="constrained")
    ax = fig.add_subplot()
    t = np.asarray(h["time"], dtype=float)
    if quantity == "contact":
        lines = [("min over the wheels", h["contact"]["min"]), ("max over the wheels", h["contact"]["max"])]
    else:
        lines = [(f"{name}{' (added)' if m['added'] else ''}", m[quantity]) for name, m in h["monitors"].items()
                 if m["on"] in kinds]
    for label, values in lines:
        ax.plot(t, _values(values) * scale, linewidth=1.0, label=label)
    if lines:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no monitor of this kind", transform=ax.transAxes, ha="center", va="center")
    name = textwrap.fill(textwrap.shorten(h.get("case_name", ""), 140), 70).replace("$", r"\$")
    ax.set_title(f"{title} at v = {h['speed']:g} m/s\n{name}", fontsize=9)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.4, alpha=0.6)
    return fig


@router.get("/{job_id}/history/{panel}.{fmt}", response_class=Response,
            responses={404: {"model": ErrorPublic}, 422: {"model": ErrorPublic},
                       200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_history_plot(job_id: str, panel: str, fmt: Literal["png", "svg"], settings: SettingsDep, owner: OwnerDep,
                      speed: Speed, train: Train = None) -> Response:
    """One panel of the time history at ``speed``: ``deck-displacement``, ``deck-acceleration``,
    ``car-acceleration`` or ``contact``."""
    if panel not in PANELS:
        raise HTTPException(404, detail=f"Plot not found; the panels are: {', '.join(PANELS)}")
    fig = plot_history(_history(job_id, speed, DEFAULT_MAX_POINTS, settings, owner, train), panel)
    return Response(plots.figure_bytes(fig, fmt), media_type=MEDIA[fmt])
