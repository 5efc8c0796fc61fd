"""One speed, the static reference, and the speed sweep.

The small interface the CLI, the API and the worker use:

* :func:`build_model` (re-exported) — the speed-independent model of a case;
* :func:`solve_speed` — peaks at one speed, a JSON-ready dict;
* :func:`case_summary` — bridge modes, the static reference and case warnings;
* :func:`run_sweep` — all of it over the speed range, optionally on several threads;
* :func:`solve_history` — the time series at one speed (plots, checks).

:func:`solver.post.results.results_document` puts per-speed results and the summary
together into the results document.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from typing import Literal

import numpy as np

from solver.case import Case, train_cases, uses_modal
from solver.case.size import (
    CROSSING_BETA_DX,
    TimeGrid,
    crossings_readable,
    rail_beta,
    static_positions,
    time_step_warning,
    top_speed,
)
from solver.case.size import time_grid as case_time_grid
from solver.model import Model, build_model
from solver.model.irregularity import Irregularity, shortest_wavelength
from solver.model.irregularity import describe as describe_irregularity
from solver.model.kinematics import Motion, wheel_shapes_over_time
from solver.model.modes import filter_cutoff_hz
from solver.model.trains import train_summary
from solver.post.convergence import convergence_block, convergence_cases, convergence_warnings, governing_runs
from solver.post.envelope import envelope_document, speed_index, train_and_speed
from solver.post.measure import Measurements, measure, peak_samples, surface_crossings
from solver.post.results import results_document
from solver.post.safety import running_safety, runs_of
from solver.post.signal import lowpass
from solver.solve.direct import march_direct
from solver.solve.integrators import StepRule
from solver.solve.modal import modal_series, static_series_modal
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
    states = _MARCH[path](model, motion, rule, grid.n_total, irregularity, grid.n_pre)
    return measure(model, states.U, states.V, states.A, states.time, motion, irregularity,
                   columns=states.columns, contact=states.contact)


def solve_speed(model: Model, speed: float, path: Path = "woodbury",
                irregularity: Irregularity | None = None) -> dict:
    """Peak responses at one speed: ``{"speed", "dt", "time_steps", "monitors", "contact", "contact_track",
    "running_safety", "warnings"}``, on the case's irregularity unless ``irregularity`` is given
    (``running_safety``: :func:`solver.post.safety.running_safety`, None for moving forces)."""
    grid = time_grid(model, speed)
    if path == "woodbury" and uses_modal(model.case):
        _, series, crossings = _modal_samples(model, speed, grid)
        load = model.vehicles.load  # bare forces: every axle carries its load over the whole running surface
        contact = {"max": float(load.max()), "min": float(load.min())}
        out = {"speed": speed, "dt": grid.dt, "time_steps": grid.n_total, "monitors": monitor_peaks(model, series,
               grid.dt, crossings), "contact": contact, "contact_track": dict(contact), "running_safety": None,
               "solution": "modal"}
        out["warnings"] = _speed_warnings(model, speed, grid.dt, contact, contact)
        return out
    m = solve_history(model, speed, path, irregularity)
    start, end = model.case.bridge_start, model.case.bridge_start + model.case.bridges_length
    on_track = np.isfinite(m.contact)
    over_bridges = on_track & (m.wheel_x >= start - 1e-9) & (m.wheel_x <= end + 1e-9)
    contact, contact_track = extremes_or_none(m.contact[over_bridges]), extremes_or_none(m.contact[on_track])
    warnings = _speed_warnings(model, speed, grid.dt, contact, contact_track)
    if model.case.hertz:
        warnings += separation_warnings(model, m)
    return {"speed": speed, "dt": grid.dt, "time_steps": grid.n_total, "monitors": monitor_peaks(model, m.monitors,
            grid.dt, m.crossings), "contact": contact, "contact_track": contact_track,
            "running_safety": running_safety(m, model.vehicles, start, end), "warnings": warnings}


def monitor_peaks(model: Model, series: dict[str, dict[str, np.ndarray]], dt: float,
                  crossings: dict[str, np.ndarray]) -> dict:
    """Per monitor the extremes of its series (``displacement``, ``moment``: max and min; ``acceleration``:
    max |a|, and on a deck also max |a| low-pass filtered at max(30 Hz, 1.5 f1, f3) of its bridge); a
    monitor's moment at the instants wheels cross it (``crossings``, :func:`solver.post.measure.crossing_moments`)
    counts towards its max."""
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
            out["moment"] = extremes(peak_samples(s, crossings, name, "moment"))
        monitors[name] = out
    return monitors


def _modal_history(model: Model, speed: float, grid: TimeGrid) -> Measurements:
    """:func:`solve_history` by the modal path (:mod:`solver.solve.modal`)."""
    time, series, crossings = _modal_samples(model, speed, grid)
    wheel_x = speed * time[:, None] + model.vehicles.offset[None, :]
    on = (wheel_x >= -1e-9) & (wheel_x <= model.case.model_length + 1e-9)
    return Measurements(time, series, np.where(on, model.vehicles.load[None, :], np.nan), wheel_x, crossings)


def _modal_samples(model: Model, speed: float, grid: TimeGrid) -> tuple[np.ndarray, dict, dict]:
    """The instants, the modal path's monitor series and their moments where the axles cross them
    (:func:`solver.post.measure.surface_crossings`; each axle carries its load P_h: at a node between two
    elements it is on the deck when it crosses)."""
    time = np.arange(grid.n_total + 1) * grid.dt
    series = modal_series(model, speed, grid.dt, grid.n_total + 1)
    load = model.vehicles.load
    return time, series, surface_crossings(model, series, speed * time, np.broadcast_to(load, (time.size, load.size)))


def extremes(x: np.ndarray) -> dict:
    """``{"max", "min"}`` of a series."""
    return {"max": float(np.max(x)), "min": float(np.min(x))}


def extremes_or_none(x: np.ndarray) -> dict:
    """:func:`extremes`, or nulls for an empty series."""
    return extremes(x) if x.size else {"max": None, "min": None}


def _speed_warnings(model: Model, speed: float, dt: float, contact: dict, track_contact: dict) -> list[dict]:
    """Warnings at one speed, each ``{"code", "text"}``; the results document groups them over speeds
    (``contact``, ``track_contact``: the extremes of the contact forces over the bridges and the modelled
    track)."""
    step = time_step_warning(model.case, speed)
    out = [step] if step else []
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
    rail_dx = _rail_moment_step(model, speed, dt)
    if not crossings_readable(rail_dx):
        out.append({"code": "coarse_dx_rail_moment",
                    "text": f"a wheel travels up to β_r Δx = {rail_dx:.2g} of the rail's decay length a step "
                            f"(> {CROSSING_BETA_DX}): the rail moments' peaks are those of the steps, which miss "
                            f"the peak under a wheel by up to {100 * min(rail_dx, 1.0):.2g} % and can be off either "
                            f"way (numerics, not physics); more steps (analysis.time_steps or dt_max) to "
                            f"β_r Δx ≤ {CROSSING_BETA_DX} mend it"})
    contact_min, track_contact_min = contact["min"], track_contact["min"]
    largest = max((abs(x) for x in (track_contact_min, track_contact["max"]) if x is not None), default=0.0)
    if largest > UNSTABLE_CONTACT * model.vehicles.load.max():
        out.append({"code": "unstable_integration",
                    "text": f"the wheel–rail forces reach {largest:.3g} N, over {UNSTABLE_CONTACT:g} times the "
                            "largest static wheel load: the time integration has gone unstable (numerics, not "
                            "physics; every result at this speed is meaningless).  Newmark without numerical "
                            "damping (γ = 1/2) with the wheels glued to the rail (rigid contact) diverges where a "
                            "wheel moves more than about a third of a rail element a step: use Wilson-θ "
                            "(θ ≥ 1.37), Newmark with γ > 1/2, or more steps (leave them to the contact model's "
                            "rule: no analysis.force_time_steps)"})
    elif contact_min is not None and contact_min < 0:
        out.append({"code": "contact_loss",
                    "text": "the wheel–rail contact force drops below zero over the bridges: "
                            "the no-separation assumption fails"})
    elif track_contact_min is not None and track_contact_min < 0:
        where = ("where wheels enter and leave the modelled track, a model boundary" if model.case.paper else
                 "the rail continues beyond them, so no model boundary: the no-separation assumption fails there, "
                 "or steps kept by analysis.force_time_steps are too coarse")
        out.append({"code": "contact_loss_track",
                    "text": f"the wheel–rail contact force drops below zero on the approaches ({where}), not over "
                            "the bridges"})
    return out


def _rail_moment_step(model: Model, speed: float, dt: float) -> float:
    """β_r Δx with Δx the farthest a wheel travels in a step at ``speed`` [m/s] (more if the train speeds up),
    where rail moments are read (:func:`solver.post.measure.surface_crossings`); else 0."""
    case = model.case
    if case.paper or case.track is None or not any(p.on == "rail" for p in model.monitors):
        return 0.0
    return rail_beta(case) * top_speed(case, speed) * dt


#: Contact forces beyond this many times the largest static wheel load mean the integration has gone unstable
#: (a wheel's dynamic force is a few times its load at most).
UNSTABLE_CONTACT = 100.0


#: Losses of contact named one by one in a speed's warning (the rest are counted).
NAMED_LOSSES = 5


def contact_losses(model: Model, m: Measurements) -> list[dict]:
    """Every interval over which a wheelset's Hertz force is zero on the modelled track: ``{"wheel", "vehicle",
    "x" [m] where it leaves the rail, "duration" [s]}`` in order of time."""
    out = []
    lost = m.contact == 0.0  # NaN (off the modelled track) is not a loss
    for h in range(lost.shape[1]):
        for start, stop in zip(*runs_of(lost[:, h])):
            out.append({"wheel": h, "vehicle": int(model.vehicles.wheel_vehicle[h]), "time": float(m.time[start]),
                        "x": float(m.wheel_x[start, h]), "duration": (stop - start) * m.dt})
    return sorted(out, key=lambda loss: loss["time"])


def separation_warnings(model: Model, m: Measurements) -> list[dict]:
    """A ``wheel_separation`` warning naming where wheels leave the rail (Hertz contact), or none."""
    losses = contact_losses(model, m)
    if not losses:
        return []
    named = "; ".join(f"wheel {loss['wheel']} (vehicle {loss['vehicle']}) at x = {loss['x']:.2f} m for "
                      f"{loss['duration'] * 1e3:.3g} ms" for loss in losses[:NAMED_LOSSES])
    more = f" and {len(losses) - NAMED_LOSSES} more" if len(losses) > NAMED_LOSSES else ""
    return [{"code": "wheel_separation", "text": f"wheels leave the rail (the Hertz force is zero): {named}{more}"}]


def static_reference(model: Model, modal: bool | None = None) -> dict:
    """Static response to the static wheel loads over a fixed grid of train positions (Δx ≤ l/10,
    :func:`static_measurements`; ``modal``: from the modal path's influence lines, by default where that
    path applies).

    Returns ``{"positions": n, "dx": Δx, "monitors": {name: {"displacement"|"moment": {"static_max", "static_min"}}}}``.
    """
    dx, n_pos = static_positions(model.case)
    m = static_measurements(model, uses_modal(model.case) if modal is None else modal)
    monitors = {}
    for name, series in m.monitors.items():
        samples = {q: peak_samples(series, m.crossings, name, q) for q in ("displacement", "moment")}
        monitors[name] = {q: {"static_max": float(x.max()), "static_min": float(x.min())} for q, x in samples.items()}
    return {"positions": n_pos, "dx": dx, "monitors": monitors}


def static_measurements(model: Model, modal: bool = False) -> Measurements:
    """The monitors' static series with the train at the positions of :func:`solver.case.size.static_positions`
    (their ``time`` is the leading axle's x [m]): by the finite elements, or ``modal`` from the simply
    supported spans' influence lines (:func:`solver.solve.modal.static_series_modal`)."""
    dx, n_pos = static_positions(model.case)
    x_lead = np.arange(n_pos) * dx
    if modal:
        wheel_x = x_lead[:, None] + model.vehicles.offset[None, :]
        loads = np.broadcast_to(model.vehicles.load, wheel_x.shape)
        series = static_series_modal(model, x_lead)
        return Measurements(x_lead, series, loads, wheel_x, surface_crossings(model, series, x_lead, loads, True))
    import scipy.linalg  # here, not at import: the modal path needs no scipy

    motion = Motion(1.0, 0.0)  # x_lead = t: the positions stand in for time
    veh = model.vehicles
    shapes, element = wheel_shapes_over_time(x_lead, model.running_offset, model.l_run, model.running_dofs.shape[0])
    # F[:, k] = Σ_h P_h N_hᵀ with the train at position k; fixed DOFs collect in a spare last row
    rows = np.where(model.running_dofs >= 0, model.running_dofs, model.n_structure)[np.maximum(element, 0)]
    loads = np.where(element >= 0, veh.load, 0.0)[:, :, None] * shapes[:, :, 0, :]
    cols = np.broadcast_to(np.arange(n_pos)[:, None, None], rows.shape)
    F = np.zeros((model.n_structure + 1, n_pos))
    np.add.at(F, (rows, cols), loads)
    ab, _ = banded_upper(model.K_s)  # K_s is banded (DOFs by station) and positive definite
    U = scipy.linalg.cho_solve_banded((scipy.linalg.cholesky_banded(ab, lower=False), False), F[:-1]).T
    return measure(model, U, None, None, x_lead, motion, static=True)


def case_summary(model: Model) -> dict:
    """The speed-independent part of the results: bridge modes, static reference, case warnings, DOF count."""
    warnings = list(model.warnings)
    if not StepRule.from_case(model.case.analysis.integrator, 1.0).unconditionally_stable:
        warnings.append("the integrator is only conditionally stable (Newmark needs 2β ≥ γ ≥ 1/2, Wilson θ ≥ 1.37): "
                        "check that Δt resolves the highest modes of the model")
    return {
        "bridge_modes": [{"bridge": m.bridge, "omega": [float(w) for w in m.omega],
                          "frequency_hz": [float(w / (2 * np.pi)) for w in m.omega]} for m in model.modes],
        "static": static_reference(model),
        "warnings": warnings,
        "n_dof": model.n_dof,
        "n_wheels": model.vehicles.n_wheels,
        "train": train_summary(model.case, model.vehicles),
        "irregularity": describe_irregularity(model.case.irregularity, model.irregularity, model.case.model_length),
    }


# --- the sweep ---------------------------------------------------------------

def run_sweep(case: Case, speeds: list[float] | None = None, workers: int = 1, path: Path = "woodbury",
              on_progress: Callable[[int, int], None] = lambda done, total: None,
              check_convergence: bool | None = None) -> dict:
    """Run every speed of the case (or ``speeds``) and return the results document; for several trains each
    train's sweep and their envelope (:mod:`solver.post.envelope`).

    ``workers`` > 1 runs that many speeds at a time on threads (the compiled kernels release the GIL, so the
    threads share one process, its imports and its models); ``on_progress(done, total)`` is called after
    each speed, counting the speeds of all trains (``total`` = trains × speeds).  ``check_convergence``
    (default: the case's ``analysis.convergence_check``) solves the governing speeds again with Δt/2 and with
    the elements halved and adds the ``convergence`` block (:mod:`solver.post.convergence`) and its warnings.
    """
    subs = train_cases(case)
    speeds = list(speeds if speeds is not None else case.analysis.speeds.values())
    models = [build_model(sub) for _, sub in subs]
    summaries = [case_summary(model) for model in models]
    results = _solve_speeds([(model, speed) for model in models for speed in speeds], workers, path, on_progress)
    n = len(speeds)
    documents = [(name, results_document(sub, summary, results[speed_index(t, 0, n):speed_index(t + 1, 0, n)]))
                 for t, ((name, sub), summary) in enumerate(zip(subs, summaries))]
    document = envelope_document(case, documents) if case.several_trains else documents[0][1]
    if case.analysis.convergence_check if check_convergence is None else check_convergence:
        by_run = {train_and_speed(k, n): r for k, r in enumerate(results)}
        block = convergence_block(case, speeds, by_run, _refined_results(case, speeds, by_run, workers, path))
        document["convergence"] = block
        document["warnings"] = document["warnings"] + convergence_warnings(block)
    return document


def _refined_results(case: Case, speeds: list[float], results: dict[tuple[int, int], dict], workers: int,
                     path: Path) -> dict[str, dict[tuple[int, int], dict]]:
    """Per refinement the per-speed results at the governing runs (train, speed position) of ``results``."""
    runs = governing_runs(case, results)
    refined = {}
    for name, cases in convergence_cases(case).items():
        models = {t: build_model(cases[t]) for t in sorted({t for t, _ in runs})}
        solved = _solve_speeds([(models[t], speeds[j]) for t, j in runs], workers, path, lambda done, total: None)
        refined[name] = dict(zip(runs, solved))
    return refined


def _solve_speeds(tasks: list[tuple[Model, float]], workers: int, path: Path,
                  on_progress: Callable[[int, int], None]) -> list[dict]:
    """:func:`solve_speed` of every (model, speed), in order: here, or on ``workers`` threads."""
    total = len(tasks)
    results: list[dict] = []

    def solve(task: tuple[Model, float]) -> dict:
        return solve_speed(task[0], task[1], path)

    on_progress(0, total)
    with ExitStack() as stack:
        if workers > 1 and total > 1:
            solved = stack.enter_context(ThreadPoolExecutor(max_workers=min(workers, total))).map(solve, tasks)
        else:
            solved = map(solve, tasks)
        for result in solved:
            results.append(result)
            on_progress(len(results), total)
    return results
