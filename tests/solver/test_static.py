"""The static reference (docs/theory.md): beam theory, train weight, DMF → 1 as v → 0,
and symmetric static influence lines on symmetric structures."""

import copy

import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, case_summary, parse_case, results_document, solve_speed, static_reference
from solver.case.size import GRAVITY as G
from solver.model.elements import hermite
from solver.model.kinematics import Motion
from solver.post.measure import measure

RTOL = 1e-3  # ±0.1 %


def one_axle_at_a_time(d: dict, spacing: float) -> dict:
    """``d`` with one vehicle of four equal moving axle forces ``spacing`` m apart (L1 = L2), so that
    only one axle is on a running surface shorter than ``spacing`` at any time; no vehicle monitors."""
    d = copy.deepcopy(d)
    d["vehicle"]["model"] = "moving_force"
    d["vehicle"]["geometry"] = {"L1": spacing, "L2": spacing, "Lt": spacing / 2}
    d["train"] = {"n_vehicles": 1, "Ld": 2 * spacing}
    d["monitors"] = [m for m in d["monitors"] if m["on"] != "vehicle"]
    return d


@pytest.mark.parametrize("span, element_length", [(10.0, 0.5), (32.0, 3.2)])
def test_midspan_point_load_on_simply_supported_beam(span, element_length):
    """max over positions of the midspan deflection = PL³/(48EI) and moment = +PL/4 (sagging positive)."""
    d = one_axle_at_a_time(case_dict("lou2007-verification"), spacing=1.2 * span)
    d["bridges"][0]["spans"] = [span]
    d["mesh"]["element_length"] = element_length
    d["monitors"] = [{"name": "mid", "on": "bridge", "x": span / 2}]
    model = build_model(parse_case(d))
    b = d["bridges"][0]
    P, EI = model.vehicles.load[0], b["E"] * b["I"]
    assert np.all(model.vehicles.load == P)
    static = static_reference(model)["monitors"]["mid"]
    assert static["displacement"]["static_max"] == pytest.approx(P * span**3 / (48 * EI), rel=RTOL)
    assert static["moment"]["static_max"] == pytest.approx(P * span / 4, rel=RTOL)
    assert static["displacement"]["static_min"] == 0.0  # no uplift: a single load, and off the bridge
    assert static["moment"]["static_min"] == pytest.approx(0.0, abs=1e-9 * P * span)


@pytest.mark.parametrize("model_name", ["full", "half", "moving_force"])
@pytest.mark.parametrize("L1, L2", [(8.75, 8.75), (7.0, 10.5)])
def test_static_wheel_loads_sum_to_the_train_weight(model_name, L1, L2):
    d = case_dict("lou2007-verification")
    d["vehicle"]["model"] = model_name
    d["vehicle"]["geometry"].update(L1=L1, L2=L2)
    if model_name == "moving_force":
        d["monitors"] = [m for m in d["monitors"] if m["on"] != "vehicle"]
    model = build_model(parse_case(d))
    v, n = d["vehicle"], d["train"]["n_vehicles"]
    mc, mt, mw = v["car_body"]["mass"], v["bogie"]["mass"], v["wheelset"]["mass"]
    load = model.vehicles.load
    assert load.size == 4 * n
    assert load.sum() == pytest.approx(n * (mc + 2 * mt + 4 * mw) * G, rel=1e-12)
    # eq. 28: rear bogie wheels carry m_c/2 · L2/(L1+L2), front bogie wheels m_c/2 · L1/(L1+L2)
    rear, front = load.reshape(n, 2, 2)[:, 0], load.reshape(n, 2, 2)[:, 1]
    np.testing.assert_allclose(rear, (mw + mt / 2 + mc / 2 * L2 / (L1 + L2)) * G, rtol=1e-12)
    np.testing.assert_allclose(front, (mw + mt / 2 + mc / 2 * L1 / (L1 + L2)) * G, rtol=1e-12)


CRAWL = [("lou2007-verification", "full"), ("lou2007-verification", "half"),
         ("lou2007-verification", "moving_force"), ("lou2007-ex1-full", "full"),
         ("lou2007-ex2-simple-spans", "full")]


@pytest.mark.parametrize("name, model_name", CRAWL)
def test_crawling_train_has_dmf_one(name, model_name):
    """At v = 0.5 m/s the bridge DMF (displacement and moment, sagging and where it occurs hogging) is 1 ± 1 %."""
    d = case_dict(name)
    d["vehicle"]["model"] = model_name
    d["monitors"] = [m for m in d["monitors"] if m["on"] == "bridge"]
    case = parse_case(d)
    model = build_model(case)
    doc = results_document(case, case_summary(model), [solve_speed(model, 0.5)])
    checked = 0
    for monitor in doc["monitors"].values():
        for quantity in ("displacement", "moment"):
            block = monitor[quantity]
            assert block["dmf"][0] == pytest.approx(1.0, abs=0.01)
            checked += 1
            if abs(block["static_min"]) > 0.05 * abs(block["static_max"]):  # a real hogging response
                assert block["dmf_min"][0] == pytest.approx(1.0, abs=0.01)
                checked += 1
    assert checked >= 2


# --- symmetric structures, symmetric influence lines --------------------------------------------------


def single_axle_response(model, x: np.ndarray):
    """Static monitor series with the train's leading axle at each of ``x`` (the only axle on the model):
    the load vector P N(x)ᵀ assembled here from the Hermite shape functions, K_s u = F, then the
    measurement path of the solver (deflection at the node, moment from the element end forces)."""
    l, n_el = model.l, model.running_dofs.shape[0]
    P = model.vehicles.load[0]
    F = np.zeros((x.size, model.n_structure))
    shapes = np.zeros((3, 4))
    for k, xk in enumerate(x):
        e = min(int(xk // l), n_el - 1)
        hermite(xk - e * l, l, shapes)
        dofs = model.running_dofs[e]
        F[k, dofs[dofs >= 0]] = P * shapes[0][dofs >= 0]
    U = np.linalg.solve(model.K_s.toarray(), F.T).T
    return measure(model, U, None, None, x, Motion(1.0, 0.0), static=True).monitors


SYMMETRIC = [  # (case, centre of the running surface, offset a of a pair of monitors at centre ± a)
    ("lou2007-verification", 16.0, 6.4),
    ("lou2007-ex1-full", 69.0, 30.0),  # midspans of the outer spans of the 3 × 30 m bridge
    ("lou2007-ex2-simple-spans", 69.0, 30.0),  # midspans of the outer simple spans
]


@pytest.mark.parametrize("name, centre, a", SYMMETRIC)
def test_symmetric_structure_has_symmetric_influence_lines(name, centre, a):
    d = one_axle_at_a_time(case_dict(name), spacing=2 * centre + 10.0)
    d["monitors"] = [{"name": "mid", "on": "bridge", "x": centre}, {"name": "left", "on": "bridge", "x": centre - a},
                     {"name": "right", "on": "bridge", "x": centre + a}]
    if d["track"]:
        d["monitors"] += [{"name": "rail_left", "on": "rail", "x": centre - a},
                          {"name": "rail_right", "on": "rail", "x": centre + a}]
    model = build_model(parse_case(d))
    length = 2 * centre
    x = np.concatenate([np.linspace(0.0, length, 93), [centre - a, centre + a, 0.37 * length]])
    ahead, mirrored = single_axle_response(model, x), single_axle_response(model, length - x)
    pairs = [("mid", "mid"), ("left", "right")] + ([("rail_left", "rail_right")] if d["track"] else [])
    for one, other in pairs:
        for q in ("displacement", "moment"):
            line = ahead[one][q]
            assert np.abs(line).max() > 0
            np.testing.assert_allclose(mirrored[other][q], line, rtol=0, atol=1e-9 * np.abs(line).max())
    # and it is an influence line: the midspan deflects most under a load at midspan
    assert x[np.argmax(ahead["mid"]["displacement"])] == pytest.approx(centre)


@pytest.mark.parametrize("name, centre, a", SYMMETRIC[1:])
def test_symmetric_train_has_symmetric_static_envelope(name, centre, a):
    """With L1 = L2 the whole train is symmetric too: the static extremes at centre ± a are equal.
    (Exactly so only where the position grid is symmetric, passage = n·Δx: 252 m = 1680 × 0.15 m here;
    not on the verification case, 146 m / 0.32 m = 456.25.)"""
    d = case_dict(name)
    d["monitors"] = [{"name": "left", "on": "bridge", "x": centre - a},
                     {"name": "right", "on": "bridge", "x": centre + a}]
    static = static_reference(build_model(parse_case(d)))["monitors"]
    for q in ("displacement", "moment"):
        for key in ("static_max", "static_min"):
            scale = abs(static["left"][q]["static_max"])
            assert static["right"][q][key] == pytest.approx(static["left"][q][key], abs=1e-9 * scale)
