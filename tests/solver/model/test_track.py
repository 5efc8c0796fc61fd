"""The track (docs/theory.md): rail on the elastic bed against Hetényi, rail on a near-rigid
bridge against rail on the embankment, and a vehicle on a near-rigid smooth track staying at rest."""

import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, parse_case, solve_history, solve_speed, static_reference
from solver.case.size import BETA_L_MAX
from solver.model.elements import beam_stiffness, consistent_mass, hermite

#: Rail monitors of the Hetényi model: mid-embankment and mid-bridge, 30 m apart.
EMBANKMENT_X, BRIDGE_X = 20.0, 50.0


def rail_model(element_length: float, stiff_bridge: float = 1e6):
    """Example 1's rail and bed on 40 m embankments either side of one 20 m bridge made ``stiff_bridge``
    times stiffer than Example 1's deck; one vehicle of four equal moving axle forces 20 m apart
    (e^(−20β) ≈ 1e-12: each acts alone on the rail)."""
    d = case_dict("lou2007-ex1-full")
    d["vehicle"]["model"] = "moving_force"
    d["vehicle"]["geometry"] = {"L1": 20.0, "L2": 20.0, "Lt": 10.0}
    d["train"]["n_vehicles"] = 1
    d["track"].update(left_approach=40.0, right_approach=40.0)
    d["bridges"] = [dict(d["bridges"][0], spans=[20.0], E=d["bridges"][0]["E"] * stiff_bridge, damping_ratio=0.0)]
    d["mesh"]["element_length"] = element_length
    d["monitors"] = [{"name": "embankment", "on": "rail", "x": EMBANKMENT_X},
                     {"name": "bridge", "on": "rail", "x": BRIDGE_X}]
    return build_model(parse_case(d))


def hetenyi(model) -> tuple[float, float]:
    """(w, M) under a point load P on an infinite beam on an elastic foundation: Pβ/(2k), P/(4β)."""
    track = model.case.track
    k, EI = track.bed.stiffness, track.rail.E * track.rail.I
    beta = (k / (4 * EI)) ** 0.25
    P = model.vehicles.load[0]
    assert np.all(model.vehicles.load == P)
    return P * beta / (2 * k), P / (4 * beta)


def static_errors(model) -> dict:
    """Relative errors of the static rail deflection and moment against Hetényi, per monitor."""
    w, M = hetenyi(model)
    static = static_reference(model)["monitors"]
    return {name: (s["displacement"]["static_max"] / w - 1, s["moment"]["static_max"] / M - 1)
            for name, s in static.items()}


@pytest.fixture(scope="module")
def fine():
    return rail_model(0.25)


def test_rail_on_elastic_bed_matches_hetenyi(fine):
    """Fine mesh (l = 0.25 m, β l = 0.35): deflection and moment under the load within 1 %."""
    for name, (err_w, err_M) in static_errors(fine).items():
        assert abs(err_w) < 0.01 and abs(err_M) < 0.01, (name, err_w, err_M)


def test_hetenyi_error_converges_at_fourth_order():
    """Hermite elements with the consistent bed matrix: the error falls as l⁴ (0.5 m → 0.25 m)."""
    errors = [static_errors(rail_model(l))["embankment"] for l in (0.5, 0.25)]
    for q in range(2):
        rate = np.log2(abs(errors[0][q]) / abs(errors[1][q]))
        assert rate == pytest.approx(4.0, abs=0.3)


def test_rail_on_near_rigid_bridge_static_equals_embankment(fine):
    static = static_reference(fine)["monitors"]
    for q in ("displacement", "moment"):
        on_bridge, on_ground = static["bridge"][q]["static_max"], static["embankment"][q]["static_max"]
        assert on_bridge == pytest.approx(on_ground, rel=1e-5)


@pytest.mark.parametrize("speed", [40.0, 80.0])
def test_rail_on_near_rigid_bridge_moves_as_on_embankment(fine, speed):
    """A moving axle force: the rail's history at mid-bridge is its history at mid-embankment 30 m
    (375 steps of 0.08 m) later while the load is within 10 m of the monitor, and the peaks agree,
    within 1e-4 of the largest value.  (Farther away the histories differ by the wave the load sends
    out as it comes onto the pinned rail end at x = 0, 20 m before the embankment monitor.)"""
    step = fine.passage_length / fine.case.analysis.time_steps
    shift, near = round((BRIDGE_X - EMBANKMENT_X) / step), round(10.0 / step)
    assert shift * step == pytest.approx(BRIDGE_X - EMBANKMENT_X, rel=1e-12)  # the grid hits both nodes
    at = round(EMBANKMENT_X / step)
    window = slice(at - near, at + near + 1)
    series = solve_history(fine, speed).monitors
    for q in ("displacement", "acceleration", "moment"):
        ground, bridge = series["embankment"][q], series["bridge"][q]
        np.testing.assert_allclose(bridge[shift:][window], ground[window], rtol=0, atol=1e-4 * np.abs(ground).max())
    peaks = solve_speed(fine, speed)["monitors"]
    for q, block in peaks["embankment"].items():
        scale = max(abs(v) for v in block.values())
        for key, value in block.items():
            assert peaks["bridge"][q][key] == pytest.approx(value, abs=1e-4 * scale)


def rigid_track_model(model_name: str, stiffening: float):
    """Example 1 with the bed, the rail and the deck ``stiffening`` times stiffer; every car-body point monitored."""
    d = case_dict("lou2007-ex1-full")
    d["vehicle"]["model"] = model_name
    d["track"]["bed"]["stiffness"] *= stiffening
    d["track"]["rail"]["I"] *= stiffening
    d["bridges"][0]["E"] *= stiffening
    d["analysis"]["time_steps"] = 1000
    n = d["train"]["n_vehicles"]
    d["monitors"] = [{"name": f"car{j}_{p}", "on": "vehicle", "vehicle": j, "point": p}
                     for j in range(n) for p in ("cg", "rear_bogie", "front_bogie")]
    return build_model(parse_case(d))


def vehicle_motion(model, speed: float) -> tuple[float, float, float]:
    """(max |car-body acceleration| [m/s²], max |car-body deflection| [m], max |R_h/P_h − 1|) over the passage."""
    m = solve_history(model, speed)
    acc = max(np.abs(s["acceleration"]).max() for s in m.monitors.values())
    disp = max(np.abs(s["displacement"]).max() for s in m.monitors.values())
    on = np.isfinite(m.contact)
    contact = np.abs(m.contact / model.vehicles.load - 1)[on].max()
    return acc, disp, contact


@pytest.mark.parametrize("model_name", ["full", "half"])
@pytest.mark.parametrize("speed", [50.0, 150.0])
def test_vehicle_on_near_rigid_smooth_track_stays_at_rest(model_name, speed):
    """Bed, rail and deck 10⁶ times stiffer: the track deflects ~1e-9 m, so the car bodies accelerate
    less than 1e-6 m/s² (measured 0.7–1.4e-7; 0.08–0.28 m/s² on Example 1's real track), move less than
    1e-8 m (2–3 mm on the real track) and every wheel keeps its static load within 1e-4 (measured
    0.7–6.4e-6).  A track only 10³ times stiffer gives 10³ times more: the response is linear in the
    track's compliance, so it vanishes for the right reason."""
    acc, disp, contact = vehicle_motion(rigid_track_model(model_name, 1e6), speed)
    assert acc < 1e-6 and disp < 1e-8 and contact < 1e-4, (acc, disp, contact)
    softer = vehicle_motion(rigid_track_model(model_name, 1e3), speed)
    assert softer[0] / acc == pytest.approx(1e3, rel=0.05)  # linear in the track's compliance: ≈ 0 for the right reason


def uniform_rail_deflection(beta_l: float, xi: float) -> float:
    """Static deflection under a unit point load at ξ (0..1) of an element in the middle of Example 1's rail on
    its bed, 30/β long each way (cubic Hermite elements of β_r·l_r = ``beta_l`` with the consistent bed matrix of
    solver.model.elements), over Hetényi's β/(2k)."""
    k, EI = 131.6e6, 206e9 * 4.074e-5  # Table 2
    beta = (k / (4 * EI)) ** 0.25
    l = beta_l / beta
    n_el = 2 * int(np.ceil(30 / beta_l))
    K = np.zeros((2 * n_el + 2, 2 * n_el + 2))
    element = beam_stiffness(EI, l) + consistent_mass(k, l)
    for e in range(n_el):
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += element
    shapes = np.zeros((3, 4))
    hermite(xi * l, l, shapes)
    mid = slice(n_el, n_el + 4)  # the DOFs of element n_el/2
    f = np.zeros(K.shape[0])
    f[mid] = shapes[0]
    u = np.linalg.solve(K, f)
    return float(shapes[0] @ u[mid]) / (beta / (2 * k))


@pytest.mark.parametrize("beta_l, largest", [(BETA_L_MAX, 0.00154), (0.5, 0.00418), (0.6, 0.00687)])
def test_the_deflection_under_a_wheel_anywhere_in_an_element_against_hetenyi(beta_l, largest):
    """Issue 9, item 4: at β_r·l_r = BETA_L_MAX (0.35) the static deflection under a wheel anywhere in an element
    is within 0.5 % of Hetényi's Pβ/2k, with a margin (0.15 %, at mid-element); 0.5 % is reached at 0.53, passed
    at 0.6 (the margin is for the contact forces: solver.case.size.BETA_L_MAX)."""
    errors = [abs(uniform_rail_deflection(beta_l, xi) - 1) for xi in np.linspace(0.0, 1.0, 11)]
    assert max(errors) == pytest.approx(largest, rel=0.01)
    assert max(errors) == pytest.approx(abs(uniform_rail_deflection(beta_l, 0.5) - 1), rel=1e-9)  # at mid-element
    assert (max(errors) <= 0.005) == (beta_l <= 0.53)
