"""One speed, the static reference, and the speed sweep.

The small interface the CLI, the API and the worker use:

* :func:`build_model` (re-exported) — the speed-independent model of a case;
* :func:`solve_speed` — peaks at one speed, a JSON-ready dict;
* :func:`case_summary` — bridge modes, the static reference and case warnings;
* :func:`run_sweep` — all of it over the speed range, optionally in a process pool;
* :func:`solve_history` — the time series at one speed (plots, checks).

:func:`solver.post.results.results_document` puts per-speed results and the summary
together into the results document.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Literal

import numpy as np
import scipy.linalg

from solver.case import Case, train_cases, uses_modal
from solver.case.size import TimeGrid, static_positions
from solver.case.size import time_grid as case_time_grid
from solver.model import Model, build_model
from solver.model.irregularity import Irregularity, shortest_wavelength
from solver.model.irregularity import describe as describe_irregularity
from solver.model.kinematics import Motion, wheel_shapes_over_time
from solver.model.modes import filter_cutoff_hz
from solver.model.trains import train_summary
from solver.post.envelope import envelope_document, speed_index
from solver.post.measure import Measurements, measure
from solver.post.results import results_document
from solver.post.signal import lowpass
from solver.solve.direct import march_direct
from solver.solve.integrators import StepRule
from solver.solve.modal import modal_series, static_reference_modal
from solver.solve.woodbury import banded_upper, march_woodbury

Path = Literal["woodbury", "direct"]
_MARCH = {"woodbury": march_woodbury, "direct": march_direct}

def time_grid(model: Model, speed: float) -> TimeGrid:
    """The model's time grid at ``speed`` [m/s] (:func:`solver.case.size.time_grid`: the rule the service sizes
    jobs with)."""
    return case_time_grid(model.case, speed)


def solve_history(model: Model, speed: float, path: Path = "woodbury",
                  irregularity: Irregularity | None = None) -> Measurements:
    """Monitor series and contact forces over the passage at initial speed ``speed`` [m/s], on the case's
    irregularity (``model.irregularity``) unless ``irregularity`` is given."""
    if irregularity is None:
        irregularity = model.irregularity
    grid = time_grid(model, speed)
    if path == "woodbury" and uses_modal(model.case):
        return _modal_history(model, speed, grid)
    motion = Motion(speed, model.case.analysis.acceleration)
    rule = StepRule.from_case(model.case.analysis.integrator, grid.dt)
    states = _MARCH[path](model, motion, rule, grid.n_total, irregularity)
    return measure(model, states.U, states.V, states.A, states.time, motion, irregularity)


def solve_speed(model: Model, speed: float, path: Path = "woodbury",
                irregularity: Irregularity | None = None) -> dict:
    """Peak responses at one speed: ``{"speed", "dt", "time_steps", "monitors", "contact", "warnings"}``, on
    the case's irregularity unless ``irregularity`` is given."""
    grid = time_grid(model, speed)
    if path == "woodbury" and uses_modal(model.case):
        series = modal_series(model, speed, grid.dt, grid.n_total + 1)
        load = model.vehicles.load  # bare forces: every axle carries its load over the whole running surface
        contact = {"max": float(load.max()), "min": float(load.min())}
        out = {"speed": speed, "dt": grid.dt, "time_steps": grid.n_total, "monitors": monitor_peaks(model, series,
               grid.dt), "contact": contact, "contact_track": dict(contact), "solution": "modal"}
        out["warnings"] = _speed_warnings(model, speed, grid.dt, contact["min"], contact["min"])
        return out
    m = solve_history(model, speed, path, irregularity)
    start, end = model.case.bridge_start, model.case.bridge_start + model.case.bridges_length
    on_track = np.isfinite(m.contact)
    over_bridges = on_track & (m.wheel_x >= start - 1e-9) & (m.wheel_x <= end + 1e-9)
    contact, contact_track = extremes_or_none(m.contact[over_bridges]), extremes_or_none(m.contact[on_track])
    warnings = _speed_warnings(model, speed, grid.dt, contact["min"], contact_track["min"])
    return {"speed": speed, "dt": grid.dt, "time_steps": grid.n_total, "monitors": monitor_peaks(model, m.monitors,
            grid.dt), "contact": contact, "contact_track": contact_track, "warnings": warnings}


def monitor_peaks(model: Model, series: dict[str, dict[str, np.ndarray]], dt: float) -> dict:
    """Per monitor the extremes of its series (``displacement``, ``moment``: max and min; ``acceleration``:
    max |a|, and on a deck also max |a| low-pass filtered at max(30 Hz, 1.5 f1, f3) of its bridge)."""
    points = {p.name: p for p in model.monitors}
    monitors = {}
    for name, s in series.items():
        out = {"displacement": extremes(s["displacement"]),
               "acceleration": {"max_abs": float(np.max(np.abs(s["acceleration"])))}}
        if points[name].on == "bridge":
            cutoff = filter_cutoff_hz(model.modes[points[name].bridge].omega / (2 * np.pi))
            out["acceleration"]["filtered_max_abs"] = float(np.max(np.abs(lowpass(s["acceleration"], dt, cutoff))))
            out["acceleration"]["filter_cutoff_hz"] = cutoff
        if "moment" in s:
            out["moment"] = extremes(s["moment"])
        monitors[name] = out
    return monitors


def _modal_history(model: Model, speed: float, grid: TimeGrid) -> Measurements:
    """:func:`solve_history` by the modal path (:mod:`solver.solve.modal`)."""
    time = np.arange(grid.n_total + 1) * grid.dt
    wheel_x = speed * time[:, None] + model.vehicles.offset[None, :]
    on = (wheel_x >= -1e-9) & (wheel_x <= model.case.model_length + 1e-9)
    contact = np.where(on, model.vehicles.load[None, :], np.nan)
    return Measurements(time, modal_series(model, speed, grid.dt, grid.n_total + 1), contact, wheel_x)


def extremes(x: np.ndarray) -> dict:
    """``{"max", "min"}`` of a series."""
    return {"max": float(np.max(x)), "min": float(np.min(x))}


def extremes_or_none(x: np.ndarray) -> dict:
    """:func:`extremes`, or nulls for an empty series."""
    return extremes(x) if x.size else {"max": None, "min": None}


def _speed_warnings(model: Model, speed: float, dt: float, contact_min: float | None,
                    track_contact_min: float | None) -> list[dict]:
    """Warnings at one speed, each ``{"code", "text"}``; the results document groups them over speeds."""
    out = []
    for mode in model.modes:
        f = mode.omega / (2 * np.pi)
        band = filter_cutoff_hz(f)  # max(30 Hz, 1.5 f1, f3): the band the time step must resolve
        f_top = f[f <= band].max()
        if dt > 1 / (10 * f_top):
            out.append({"code": f"coarse_dt_b{mode.bridge}",
                        "text": f"Δt exceeds T/10 of bridge {mode.bridge}'s mode at {f_top:.3g} Hz (band up to "
                                f"max(30 Hz, 1.5 f1, f3) = {band:.3g} Hz): accelerations are not to be trusted"})
    wavelength = shortest_wavelength(model.case.irregularity)
    if wavelength and dt > wavelength / (10 * speed):
        out.append({"code": "coarse_dt_irregularity",
                    "text": f"Δt exceeds a tenth of the period λ/v of the shortest irregularity wavelength "
                            f"λ = {wavelength:.3g} m: the wheel–rail forces from the irregularity are coarse"})
    if contact_min is not None and contact_min < 0:
        out.append({"code": "contact_loss",
                    "text": "the wheel–rail contact force drops below zero over the bridges: "
                            "the no-separation assumption fails"})
    elif track_contact_min is not None and track_contact_min < 0:
        out.append({"code": "contact_loss_track",
                    "text": "the wheel–rail contact force drops below zero on the approaches (where wheels enter "
                            "and leave the modelled track, a model boundary), not over the bridges"})
    return out


def static_reference(model: Model) -> dict:
    """Static response to the static wheel loads over a fixed grid of train positions (Δx ≤ l/10).

    Returns ``{"positions": n, "dx": Δx, "monitors": {name: {"displacement"|"moment": {"static_max", "static_min"}}}}``.
    """
    dx, n_pos = static_positions(model.case)
    x_lead = np.arange(n_pos) * dx
    motion = Motion(1.0, 0.0)  # x_lead = t: the positions stand in for time
    veh = model.vehicles
    shapes, element = wheel_shapes_over_time(x_lead, veh.offset, model.l, model.running_dofs.shape[0])
    # F[:, k] = Σ_h P_h N_hᵀ with the train at position k; fixed DOFs collect in a spare last row
    rows = np.where(model.running_dofs >= 0, model.running_dofs, model.n_structure)[np.maximum(element, 0)]
    loads = np.where(element >= 0, veh.load, 0.0)[:, :, None] * shapes[:, :, 0, :]
    cols = np.broadcast_to(np.arange(n_pos)[:, None, None], rows.shape)
    F = np.zeros((model.n_structure + 1, n_pos))
    np.add.at(F, (rows, cols), loads)
    ab, _ = banded_upper(model.K_s)  # K_s is banded (DOFs by station) and positive definite
    U = scipy.linalg.cho_solve_banded((scipy.linalg.cholesky_banded(ab, lower=False), False), F[:-1]).T
    m = measure(model, U, None, None, x_lead, motion, static=True)
    monitors = {}
    for name, series in m.monitors.items():
        monitors[name] = {q: {"static_max": float(series[q].max()), "static_min": float(series[q].min())}
                          for q in ("displacement", "moment")}
    return {"positions": n_pos, "dx": dx, "monitors": monitors}


def case_summary(model: Model) -> dict:
    """The speed-independent part of the results: bridge modes, static reference, case warnings, DOF count."""
    warnings = list(model.warnings)
    if not StepRule.from_case(model.case.analysis.integrator, 1.0).unconditionally_stable:
        warnings.append("the integrator is only conditionally stable (Newmark needs 2β ≥ γ ≥ 1/2, Wilson θ ≥ 1.37): "
                        "check that Δt resolves the highest modes of the model")
    return {
        "bridge_modes": [{"bridge": m.bridge, "omega": [float(w) for w in m.omega],
                          "frequency_hz": [float(w / (2 * np.pi)) for w in m.omega]} for m in model.modes],
        "static": static_reference_modal(model) if uses_modal(model.case) else static_reference(model),
        "warnings": warnings,
        "n_dof": model.n_dof,
        "n_wheels": model.vehicles.n_wheels,
        "train": train_summary(model.case, model.vehicles),
        "irregularity": describe_irregularity(model.case.irregularity, model.irregularity, model.case.model_length),
    }


# --- the sweep ---------------------------------------------------------------

_worker_model: Model | None = None


def _init_worker(case_json: str) -> None:
    global _worker_model
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _worker_model = build_model(Case.model_validate_json(case_json))


def _solve_in_worker(args: tuple[float, str]) -> dict:
    speed, path = args
    return solve_speed(_worker_model, speed, path)


def run_sweep(case: Case, speeds: list[float] | None = None, workers: int = 1, path: Path = "woodbury",
              on_progress: Callable[[int, int], None] = lambda done, total: None) -> dict:
    """Run every speed of the case (or ``speeds``) and return the results document.

    ``workers`` > 1 spreads the speeds over a process pool; ``on_progress(done, total)`` is called
    after each speed.
    """
    if case.several_trains:  # each train's sweep and the envelope (solver.post.envelope)
        return _run_envelope(case, speeds, workers, path, on_progress)
    speeds = list(speeds if speeds is not None else case.analysis.speeds.values())
    model = build_model(case)
    summary = case_summary(model)
    results: list[dict] = []

    def done(result: dict) -> None:
        results.append(result)
        on_progress(len(results), len(speeds))

    on_progress(0, len(speeds))
    # The first speed runs here, which also loads the compiled kernels before the pool forks.
    done(solve_speed(model, speeds[0], path))
    if workers <= 1 or len(speeds) < 3:
        for speed in speeds[1:]:
            done(solve_speed(model, speed, path))
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(), initializer=_init_worker,
                                 initargs=(case.model_dump_json(),)) as pool:
            for result in pool.map(_solve_in_worker, [(s, path) for s in speeds[1:]]):
                done(result)
    return results_document(case, summary, results)


def _run_envelope(case: Case, speeds: list[float] | None, workers: int, path: Path,
                  on_progress: Callable[[int, int], None]) -> dict:
    """Every train's sweep and the envelope document; progress counts speed indices over all trains."""
    subs = train_cases(case)
    n = len(speeds) if speeds is not None else case.analysis.speeds.count
    documents = []
    for t, (name, sub) in enumerate(subs):
        doc = run_sweep(sub, speeds, workers, path,
                        lambda done, total, t=t: on_progress(speed_index(t, done, n), len(subs) * n))
        documents.append((name, doc))
    return envelope_document(case, documents)


def _pool_context():
    """fork where there is one (children inherit the loaded kernels), else the platform default."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else None)
