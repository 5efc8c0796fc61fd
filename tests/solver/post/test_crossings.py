"""The bending moment where a wheel crosses a point of the running surface (solver.post.measure.crossing_moments):
the kink under the wheel read between the steps, so that a rail moment's peak does not depend on where the
steps happen to put the wheels."""

import copy

import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, parse_case, solve_history, solve_speed
from solver.post.measure import crossing_moments
from solver.sweep import static_measurements


def test_a_kinked_series_is_read_exactly_between_its_samples():
    """Two wheels at 3 m/s pass x = 10 m, 4 m apart, with forces 50 and 80 kN, over a linear trend: the moment at
    x is piecewise linear in time with a slope jump R_h v at each crossing.  Sampled at 0.037 s (Δx = 0.111 m,
    neither wheel at x at a sample), the reading recovers both peaks to rounding; the samples miss them."""
    v, x, R = 3.0, 10.0, np.array([50e3, 80e3])
    t = np.arange(0.0, 6.0, 0.037)
    x_lead, offset = 1.0 + v * t, np.array([0.0, -4.0])
    d = x_lead[:, None] + offset[None, :] - x
    peak = np.array([20e3, 31e3])  # the moment at x at each crossing, over the trend 500 t
    t_cross = (x - 1.0 + np.array([0.0, 4.0])) / v
    # M = Σ_h (peak_h − R_h |δ_h|/2) near wheel h, made exact by using each wheel's own window
    near = np.argmin(np.abs(d), axis=1)
    moment = peak[near] - R[near] * np.abs(d[np.arange(t.size), near]) / 2 + 500 * (t - t_cross[near])
    contact = np.broadcast_to(R, d.shape)
    reading = np.sort(crossing_moments(moment, x_lead, offset, contact, x))
    np.testing.assert_allclose(reading, np.sort(peak), rtol=1e-12)
    assert moment.max() < peak.max() * (1 - 2e-3)


def uniform_rail(time_steps: int, bogie_arm: float = 10.0) -> dict:
    """Example 1's rail on its bed (the default model, not the paper preset) over 40 m approaches and a 20 m deck
    10⁶ times stiffer, so the rail is uniform; one vehicle of four moving axle forces 20 m apart; a rail monitor
    at 50 m; ``time_steps`` over the passage; the axles ``bogie_arm`` (L_t) either side of the bogie pivots."""
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d.pop("preset")
    d["vehicle"]["model"] = "moving_force"
    d["vehicle"]["geometry"] = {"L1": 20.0, "L2": 20.0, "Lt": bogie_arm}
    d["train"]["n_vehicles"] = 1
    d["track"].update(left_approach=40.0, right_approach=40.0)
    d["bridges"] = [dict(d["bridges"][0], spans=[20.0], E=d["bridges"][0]["E"] * 1e6, damping_ratio=0.0)]
    d["mesh"]["element_length"] = 0.5
    d["analysis"].update(speeds={"start": 5.0, "stop": 5.0, "step": 1.0}, time_steps=time_steps)
    d["monitors"] = [{"name": "rail", "on": "rail", "x": 50.0}]
    return d


@pytest.mark.parametrize("time_steps", [3000, 4321])
def test_the_rail_moment_peak_is_hetenyis_whatever_the_step(time_steps):
    """At 5 m/s (v/v_cr < 0.01: the rail's response is static) the peak moment at the monitor is Hetényi's
    P/(4β) within 0.5 % with Δx = 5.3 and 3.7 cm between steps (β Δx = 0.075, 0.052; measured +0.25 % and
    +0.11 %, falling as Δx²), where the largest moment of the steps alone is 6.9 % and 3.1 % below it."""
    model = build_model(parse_case(uniform_rail(time_steps)))
    track = model.case.track
    beta = (track.bed.stiffness / (4 * track.rail.E * track.rail.I)) ** 0.25
    hetenyi = model.vehicles.load.max() / (4 * beta)
    peak = solve_speed(model, 5.0)["monitors"]["rail"]["moment"]["max"]
    assert peak == pytest.approx(hetenyi, rel=5e-3)
    series = solve_history(model, 5.0).monitors["rail"]["moment"]
    assert series.max() < hetenyi * (1 - 0.02)  # (what the reading mends)


def test_the_static_reference_reads_the_axles_it_steps_past():
    """The static reference steps the train by l/10 = 5 cm.  With the axles of each bogie 20.026 m apart, two of
    the four pass the monitor 2.4 cm from a position: their readings are Hetényi's P/(4β) within 1e-4
    (measured 1e-5), where the positions alone give 6.6 % less (up to β Δx = 7 %)."""
    model = build_model(parse_case(uniform_rail(3000, bogie_arm=10.013)))
    track = model.case.track
    beta = (track.bed.stiffness / (4 * track.rail.E * track.rail.I)) ** 0.25
    hetenyi = model.vehicles.load.max() / (4 * beta)
    readings = np.sort(static_measurements(model).crossings["rail"])
    assert len(readings) == 4
    np.testing.assert_allclose(readings, hetenyi, rtol=1e-4)
