"""The bending moment where a wheel crosses a point of the running surface (solver.post.measure.crossing_moments):
the kink under the wheel read between the steps, so that a rail moment's peak does not depend on where the
steps happen to put the wheels."""

import copy

import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, parse_case, solve_history, solve_speed
from solver.post.measure import crossing_moments
from solver.sweep import static_measurements, static_reference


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


@pytest.mark.parametrize("solution", ["modal", "finite_element"])
def test_no_reading_at_a_deck_end_or_a_joint(solution):
    """Two 20 m spans without track, monitors at the first deck's ends (x = 0 and the joint at 20 m), where
    M = 0 and there is no kink to read, and at its midspan: the ends get no reading and their moments stay 0,
    the midspan's reading is the peak (a bare axle force crosses it)."""
    span = {"spans": [20.0], "E": 3e10, "I": 2.0, "mass_per_length": 15_000.0, "damping_ratio": 0.02}
    d = {"name": "two spans", "train": {"library": "HSLM-A1"}, "track": None, "bridges": [span, dict(span)],
         "mesh": {"element_length": 0.5},
         "analysis": {"speeds": {"start": 110.0, "stop": 110.0, "step": 1.0}, "time_steps": 10, "dt_max": 1e-3,
                      "solution": solution},
         "monitors": [{"name": "start", "on": "bridge", "x": 0.0, "bridge": 0},
                      {"name": "joint", "on": "bridge", "x": 20.0, "bridge": 0},
                      {"name": "mid", "on": "bridge", "x": 10.0, "bridge": 0}]}
    model = build_model(parse_case(d))
    history = solve_history(model, 110.0)
    assert set(history.crossings) == {"mid"} and history.crossings["mid"].size > 0
    peaks = solve_speed(model, 110.0)["monitors"]
    static = static_reference(model)["monitors"]
    dynamic_scale, static_scale = peaks["mid"]["moment"]["max"], static["mid"]["moment"]["static_max"]
    for name in ("start", "joint"):
        assert peaks[name]["moment"]["max"] == pytest.approx(0.0, abs=1e-6 * dynamic_scale)
        assert static[name]["moment"]["static_max"] == pytest.approx(0.0, abs=1e-6 * static_scale)
    assert peaks["mid"]["moment"]["max"] == max(history.monitors["mid"]["moment"].max(), history.crossings["mid"].max())


@pytest.mark.parametrize("integrator, tolerance", [
    ({"method": "newmark", "beta": 0.25, "gamma": 0.5}, 2e-4),
    ({"method": "wilson_theta", "theta": 1.4}, 3e-2),
])
def test_the_fit_is_exact_for_newmark_and_high_for_wilson_theta(integrator, tolerance):
    """At β Δx = 0.15 (1500 steps, twice the default rule's step) the fit on its own: Newmark's stepped states are
    equilibria with the axle where it is, and the reading is Hetényi's P/(4β) within 2e-4 (measured +1e-4);
    Wilson-θ's blend the axle's positions over the stretched step and read high, within 3 % (measured +0.7 …
    +2.3 %; the steps alone are 3.2 % low).  So the results read rail moments at the crossings only up to
    β Δx = 0.1, and here keep the steps' peak."""
    d = uniform_rail(1500)
    d["analysis"]["integrator"] = integrator
    model = build_model(parse_case(d))
    track = model.case.track
    beta = (track.bed.stiffness / (4 * track.rail.E * track.rail.I)) ** 0.25
    hetenyi = model.vehicles.load.max() / (4 * beta)
    history = solve_history(model, 5.0)
    assert "rail" not in history.crossings
    offset = model.vehicles.offset
    x_lead = history.wheel_x[:, 0] - offset[0]
    readings = crossing_moments(history.monitors["rail"]["moment"], x_lead, offset, history.contact, 50.0)
    assert readings.size == 4
    assert np.all(readings >= hetenyi * (1 - 1e-4)) and np.all(readings <= hetenyi * (1 + tolerance))


def test_the_paper_preset_reads_its_series_only():
    """Under the paper preset the peaks are those of the stepped series, as the paper's were."""
    model = build_model(parse_case(case_dict("lou2007-ex1-full")))
    history = solve_history(model, 104.0)
    assert history.crossings == {}
    assert solve_speed(model, 104.0)["monitors"]["rail_mid"]["moment"]["max"] == \
        history.monitors["rail_mid"]["moment"].max()


def test_coarse_steps_for_the_rail_moment_are_named():
    """β_r Δx = 0.15 (1500 steps) is warned about as numerics with its remedy; 0.075 (3000 steps) is not."""
    coarse, fine = (solve_speed(build_model(parse_case(uniform_rail(n))), 5.0)["warnings"] for n in (1500, 3000))
    [warning] = [w for w in coarse if w["code"] == "coarse_dx_rail_moment"]
    assert "β_r Δx = 0.15" in warning["text"] and "numerics" in warning["text"] and "time_steps" in warning["text"]
    assert not [w for w in fine if w["code"] == "coarse_dx_rail_moment"]


def test_example_1_rail_moment_converges_where_the_steps_missed_it():
    """Example 1, default model, 22 m/s: the rail moment's peak against the same run with 4× the steps.  Read at
    the crossings it is within 0.3 % (measured 0.09 %); the steps alone were 2.5 % off there."""
    d = copy.deepcopy(case_dict("lou2007-ex1-full"))
    d.pop("preset")
    d["monitors"] = [m for m in d["monitors"] if m["name"] == "rail_mid"]
    model = build_model(parse_case(d))
    steps = solve_speed(model, 22.0)["time_steps"]
    d["analysis"].update(time_steps=4 * steps, force_time_steps=True)
    fine = build_model(parse_case(d))
    coarse_peak = solve_speed(model, 22.0)["monitors"]["rail_mid"]["moment"]["max"]
    fine_peak = solve_speed(fine, 22.0)["monitors"]["rail_mid"]["moment"]["max"]
    assert coarse_peak == pytest.approx(fine_peak, rel=3e-3)


def test_no_reading_where_the_steps_reach_the_next_wheel():
    """Two wheels 2 m apart sampled every 1.2 m: the four samples around one crossing reach the other wheel's
    kink, so neither crossing is read (the peak is then the steps'); every 0.3 m both are, exactly."""
    x, offset = 10.0, np.array([0.0, -2.0])
    for dx, readings in ((1.2, []), (0.3, [1e4, 1e4])):
        x_lead = np.arange(0.0, 20.0, dx) + 0.013
        d = x_lead[:, None] + offset[None, :] - x
        moment = np.sum(1e4 - 5e3 * np.abs(d), axis=1)
        contact = np.full(d.shape, 1e4)
        np.testing.assert_allclose(crossing_moments(moment, x_lead, offset, contact, x), readings, rtol=1e-12)


def test_rail_monitors_at_the_ends_of_the_modelled_track_see_the_wheels_on_the_continuation():
    """The rail continues beyond both ends of the modelled track; at its ends (x = 0 and 100 m) a rail monitor's
    moment takes the wheels on the continuation into account as those inside do: on the uniform rail its static
    and dynamic peaks are those 0.5 m inside, within 1e-4 and 0.5 %."""
    d = uniform_rail(3000)
    d["monitors"] = [{"name": name, "on": "rail", "x": x}
                     for name, x in (("start", 0.0), ("inside", 0.5), ("end", 100.0), ("before_end", 99.5))]
    model = build_model(parse_case(d))
    static = static_reference(model)["monitors"]
    peaks = solve_speed(model, 5.0)["monitors"]
    for end, inside in (("start", "inside"), ("end", "before_end")):
        assert static[end]["moment"]["static_max"] == pytest.approx(static[inside]["moment"]["static_max"], rel=1e-4)
        assert peaks[end]["moment"]["max"] == pytest.approx(peaks[inside]["moment"]["max"], rel=5e-3)
