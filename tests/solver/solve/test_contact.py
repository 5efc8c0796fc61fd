"""Hertz contact (issue 9): the default contact model against physics it must reproduce.

Every case here is small (one or two vehicles, a 12 m deck, 6 m approaches) so that each test takes a second
or two; the full-size checks (Example 1 against l/2 and 4× the steps) are scripts/vehicle_convergence.py,
recorded in docs/theory.md.
"""

import copy

import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, parse_case
from solver.case.size import hertz_constant
from solver.model.kinematics import Motion
from solver.post.measure import measure
from solver.post.safety import UNLOADING_FILTER_HZ
from solver.post.signal import lowpass
from solver.solve.integrators import StepRule
from solver.solve.woodbury import march_woodbury
from solver.sweep import solve_history, solve_speed, time_grid


def small_case(model: str = "full", n_vehicles: int = 1, span: float = 12.0, approach: float = 6.0,
               stiff_deck: bool = False) -> dict:
    """Example 1's vehicle, rail and bed (without the paper preset) over one deck of ``span`` between two
    approaches; ``stiff_deck``: the deck 1000× stiffer, so that the track is uniform end to end."""
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d.pop("preset")
    d["vehicle"]["model"] = model
    d["train"]["n_vehicles"] = n_vehicles
    d["track"]["left_approach"] = d["track"]["right_approach"] = approach
    d["bridges"][0]["spans"] = [span]
    if stiff_deck:
        d["bridges"][0]["E"] *= 1000
    mid = approach + span / 2
    d["monitors"] = [{"name": "bridge_mid", "on": "bridge", "x": mid}, {"name": "rail_mid", "on": "rail", "x": mid},
                     {"name": "car_first", "on": "vehicle", "vehicle": 0, "point": "cg"},
                     {"name": "car_last", "on": "vehicle", "vehicle": -1, "point": "cg"}]
    return d


def car_acceleration(history) -> float:
    return max(float(np.max(np.abs(s["acceleration"]))) for name, s in history.monitors.items()
               if name.startswith("car"))


@pytest.mark.parametrize("model", ["full", "half"])
@pytest.mark.parametrize("speed", [50.0, 125.0, 200.0])
def test_uniform_track_carries_the_static_load(model, speed):
    """Smooth rail on a uniform support: every raw contact force within 1 % of P_h on the whole modelled track,
    car-body |a| < 0.01 m/s² (physics: R = P, a = 0; the track's critical speed is about 800 m/s)."""
    model_ = build_model(parse_case(small_case(model, n_vehicles=2, stiff_deck=True)))
    h = solve_history(model_, speed)
    P = model_.vehicles.load
    error = np.nanmax(np.abs(h.contact / P[None, :] - 1))
    assert np.isfinite(h.contact).sum() > 0.2 * h.contact.size  # wheels on the modelled track
    assert error < 0.01, error
    assert car_acceleration(h) < 0.01


def test_the_passage_starts_in_static_equilibrium():
    """At t = 0 every wheelset carries exactly P_h (the vehicles are statically determinate) and nothing
    jumps in the first steps."""
    model = build_model(parse_case(small_case(stiff_deck=True)))
    h = solve_history(model, 100.0)
    on = np.isfinite(h.contact[0])
    assert on.any()
    np.testing.assert_allclose(h.contact[0, on], model.vehicles.load[on], rtol=5e-3)


def test_contact_element_alone_against_the_linearised_steady_amplitude():
    """A wheelset under constant load on a rigid running surface with a sinusoidal irregularity (amplitude 0.6 % of
    δ0): the steady amplitude of R − P equals the closed form of the linearised wheelset,
    m_w ÿ + c_p ẏ + (k_p + k_H) y = k_H r, ΔR = k_H (y − r), k_H = dR/dδ at δ0 — the bogie made 100× heavier so
    that it stays put at 100 Hz (with Example 1's bogie the damper c_p drags it along: +19 %)."""
    d = small_case(span=30.0, approach=0.0)
    d["track"] = None
    d["monitors"] = [{"name": "bridge_mid", "on": "bridge", "x": 15.0}]
    d["bridges"][0].update(E=d["bridges"][0]["E"] * 1e6, damping_ratio=0.0)
    c_p = 4e5  # the start-up dies out within the first metres (ζ ≈ 0.1)
    d["vehicle"]["primary"]["damping"] = c_p
    d["vehicle"]["bogie"] = {key: 100 * value for key, value in d["vehicle"]["bogie"].items()}
    amplitude, wavelength, speed = 5e-7, 1.0, 100.0
    d["irregularity"] = {"kind": "sinusoid", "amplitude": amplitude, "wavelength": wavelength, "ramp": 2.0}
    d["analysis"]["time_steps"] = 6000
    model = build_model(parse_case(d))
    veh = model.vehicles
    h = solve_history(model, speed)
    lead = int(np.argmax(veh.offset))
    x = h.wheel_x[:, lead]
    steady = (x > 12.0) & (x < 27.0)
    measured = (np.nanmax(h.contact[steady, lead]) - np.nanmin(h.contact[steady, lead])) / 2
    G, P = hertz_constant(0.43), veh.load[lead]
    k_H = 3.0 * np.sqrt(G * (P / 2) ** (2 / 3)) / G**1.5
    omega = 2 * np.pi * speed / wavelength
    H = k_H / (veh.k_p[lead] + k_H - veh.m_w[lead] * omega**2 + 1j * c_p * omega)
    expected = k_H * abs(H - 1) * amplitude
    assert measured == pytest.approx(expected, rel=0.01)


def test_separation_over_a_dip_follows_the_free_wheelset():
    """A cosine dip 3 mm deep and 2 m long at 100 m/s: the leading wheelset leaves the rail (R = 0 over an
    interval, never below) and meanwhile obeys m_w ÿ + c_p(ẏ − ẏ_t) + k_p(y − y_t) = P_h, the bogie's
    point y_t from the run."""
    from scipy.integrate import solve_ivp
    from scipy.interpolate import CubicSpline

    d = small_case(approach=12.0)
    x = np.linspace(0.0, d["track"]["left_approach"] * 2 + 12.0, 1801)
    start, length, depth = 8.0, 2.0, 3e-3
    inside = (x >= start) & (x <= start + length)
    r = np.where(inside, depth / 2 * (1 - np.cos(2 * np.pi * (x - start) / length)), 0.0)
    d["irregularity"] = {"kind": "profile", "x": x.tolist(), "r": r.tolist()}
    model = build_model(parse_case(d))
    veh = model.vehicles
    speed = 100.0
    grid = time_grid(model, speed)
    motion = Motion(speed, 0.0)
    states = march_woodbury(model, motion, StepRule.from_case(model.case.analysis.integrator, grid.dt),
                            grid.n_total, model.irregularity, grid.n_pre)
    m = measure(model, states.U, states.V, states.A, states.time, motion, model.irregularity,
                columns=states.columns, contact=states.contact)
    lead = int(np.argmax(veh.offset))
    R = m.contact[:, lead]
    assert np.nanmin(R) == 0.0
    free = np.flatnonzero(R == 0.0)
    first = free[: np.argmax(np.diff(free) > 1)] if np.any(np.diff(free) > 1) else free  # the first flight
    k0, k1 = first[0] + 1, first[-1] - 1  # steps wholly in flight
    assert (k1 - k0) * grid.dt > 2e-3  # a real interval of flight, not a single step
    n_s = model.n_structure
    iy, it, iw = states.columns[n_s + np.array([veh.bogie_y[lead], veh.bogie_theta[lead], veh.wheelset[lead]])]
    t = states.time
    bogie = CubicSpline(t, states.U[:, iy] + veh.arm[lead] * states.U[:, it])
    bogie_v = CubicSpline(t, states.V[:, iy] + veh.arm[lead] * states.V[:, it])
    m_w, k_p, c_p, P = veh.m_w[lead], veh.k_p[lead], veh.c_p[lead], veh.load[lead]

    def wheelset(time, y):
        return [y[1], (P - k_p * (y[0] - bogie(time)) - c_p * (y[1] - bogie_v(time))) / m_w]

    ode = solve_ivp(wheelset, (t[k0], t[k1]), [states.U[k0, iw], states.V[k0, iw]], rtol=1e-10, atol=1e-13)
    fall = states.U[k1, iw] - states.U[k0, iw]
    assert fall > 0  # the preload pushes it down
    assert ode.y[0, -1] == pytest.approx(states.U[k1, iw], abs=0.01 * fall)


def test_results_over_the_bridge_do_not_depend_on_the_approach_length():
    """Approaches of 6, 12 and 24 m before a 30 m span (the rail continued beyond them in every case): deck
    and car-body peaks within 1 %."""
    peaks = []
    for approach in (6.0, 12.0, 24.0):
        model = build_model(parse_case(small_case(approach=approach, span=30.0)))
        h = solve_history(model, 100.0)
        peaks.append((float(np.max(h.monitors["bridge_mid"]["displacement"])),
                      float(np.max(np.abs(h.monitors["bridge_mid"]["moment"]))), car_acceleration(h)))
    for other in peaks[:2]:
        np.testing.assert_allclose(other, peaks[2], rtol=0.01)


def test_rigid_contact_error_falls_with_the_rail_element():
    """Rigid contact (the paper's, outside the paper preset: the rail continued, a static start) on a uniform track
    at 200 m/s, 4000 steps: the raw contact force's largest error falls as the rail elements shrink (the wheel is
    glued to the rail's curvature v²N″, which jumps at every node), within 5 % of P at l_r = 0.1 m; filtered at
    20 Hz as the running-safety check reads it, within 1 % over the deck at every l_r."""
    errors, filtered = [], []
    for l_r in (1.5 / 7, 0.15, 0.1):
        d = small_case(stiff_deck=True)
        d["contact"] = {"model": "rigid"}
        d["mesh"]["rail_element_length"] = l_r
        d["analysis"]["time_steps"] = 4000
        model = build_model(parse_case(d))
        h = solve_history(model, 200.0)
        relative = h.contact / model.vehicles.load[None, :]
        errors.append(float(np.nanmax(np.abs(relative - 1))))
        filtered.append(max(_filtered_error(relative[:, w], h.wheel_x[:, w], h.time) for w in range(relative.shape[1])))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.05, errors
    assert max(filtered) < 0.01, filtered  # the running-safety filter (20 Hz) leaves the mesh's v/l_r ripple out


def _filtered_error(relative: np.ndarray, x: np.ndarray, time: np.ndarray) -> float:
    """Largest |R̃/P − 1| of one wheel over the deck (6 to 18 m), R̃ its contact force while on the modelled track
    low-pass filtered as the running-safety check filters it (solver.post.safety; over the bridges, where the
    filter has settled from the record's start)."""
    on = np.isfinite(relative)
    deck = (x[on] >= 6.0) & (x[on] <= 18.0)
    filtered = lowpass(relative[on], time[1] - time[0], UNLOADING_FILTER_HZ)
    return float(np.max(np.abs(filtered[deck] - 1)))


@pytest.mark.parametrize("time_steps, force, unstable", [(2000, True, True), (4000, True, False), (2000, False, False)])
def test_an_unstable_integration_is_named_as_numerics(time_steps, force, unstable):
    """Example 1's default model with rigid contact and Newmark's average acceleration (no numerical damping): with
    2000 steps kept (force_time_steps; a wheel moves 0.59 of a rail element a step) the forces grow without bound
    (≈ 1e22 N at 70 m/s), and the warning says the integration is unstable instead of blaming the no-separation
    assumption; with 4000 (0.29) the run stays bounded and no such warning is given.  Not forced, the 2000 steps
    are refined by the contact model's rule (4 steps per rail element) and say so."""
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d.pop("preset")
    d["contact"] = {"model": "rigid"}
    d["analysis"].update(time_steps=time_steps, integrator={"method": "newmark"}, force_time_steps=force)
    d["monitors"] = [m for m in d["monitors"] if m["name"] == "bridge_mid"]
    model = build_model(parse_case(d))
    result = solve_speed(model, 70.0)
    codes = [w["code"] for w in result["warnings"]]
    assert ("unstable_integration" in codes) == unstable
    if unstable:
        assert "contact_loss" not in codes
    assert ("dt_refined" in codes) == (not force)
    refined = np.ceil(model.passage_length / (model.l_run / 4) - 1e-9)  # 4 steps per rail element (0.054 m a step)
    assert result["time_steps"] == (time_steps if force else refined) and refined > 4000


def test_a_contact_loss_on_the_continued_rail_blames_no_model_boundary():
    """Rigid contact, Newmark, 0.375 m rail elements and 100 steps kept (a wheel moves 1.1 elements a step): the
    contact force drops below zero on the approaches only.  The rail continues beyond them, so the warning does not
    blame the model's rail ends (the paper preset's boundary) but the no-separation assumption or the forced steps."""
    d = small_case(span=15.0, approach=3.0)
    d["contact"] = {"model": "rigid"}
    d["mesh"]["rail_element_length"] = 0.375
    d["analysis"].update(time_steps=100, force_time_steps=True, integrator={"method": "newmark"})
    warnings = {w["code"]: w["text"] for w in solve_speed(build_model(parse_case(d)), 70.0)["warnings"]}
    assert "coarse_dt_contact" in warnings
    text = warnings["contact_loss_track"]
    assert "no model boundary" in text and "force_time_steps" in text
