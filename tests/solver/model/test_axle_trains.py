"""Any train as moving axle forces, ``{"axles": [{"x", "load"}, ...]}``: the AVE of ``examples/data``, its
validation (errors at the field), the same numbers as HSLM-A1 given as a library train, the static
reference against influence lines, and axle trains in envelopes."""

import copy
import json

import numpy as np
import pytest
from conftest import ROOT, case_dict

from solver import build_model, case_summary, parse_case, run_sweep
from solver.case.describe import describe_train
from solver.case.library import HSLM_A, hslm_a_axles
from solver.case.schema import MAX_AXLES
from tests.solver.case.test_case_validation import assert_error

AVE = json.loads((ROOT / "examples" / "data" / "ave-axles.json").read_text())
AVE_CASE = case_dict("ave-20m-simple-span")


def axle_case(train: dict, **analysis) -> dict:
    """The shipped AVE case with ``train`` and the analysis changed."""
    d = copy.deepcopy(AVE_CASE)
    d["train"] = train
    d["analysis"].update(analysis)
    return d


def hslm_a1_axles() -> list[dict]:
    N, D, d, P = HSLM_A["HSLM-A1"]
    return [{"x": float(x), "load": P} for x in hslm_a_axles(N, D, d)]


def test_the_shipped_ave_is_the_data_file():
    case = parse_case(AVE_CASE)
    train = case.single_train
    assert train.kind == "axles" and train.name == "AVE"
    assert [(a.x, a.load) for a in train.axles] == [(a["x"], a["load"]) for a in AVE["axles"]]
    veh = build_model(case).vehicles
    assert veh.n_wheels == 52 and veh.n_dof == 0
    np.testing.assert_allclose(-veh.offset, [a["x"] for a in AVE["axles"]])
    np.testing.assert_allclose(veh.load, [a["load"] for a in AVE["axles"]])
    assert veh.load.sum() == pytest.approx(8429.2e3)  # "8429 kN in all"
    assert case.consist().length == pytest.approx(393.31)
    assert describe_train(case) == "AVE (52 moving axle forces)"


def test_static_reference_is_the_sum_of_axle_influence_lines():
    """Midspan static deflection and moment = the largest over the train's positions of Σ P_h·δ(a_h), with
    the simply supported beam's influence lines δ(a) = a(3L² − 4a²)/(48EI), M(a) = a/2 (a ≤ L/2)."""
    case = parse_case(axle_case(AVE_CASE["train"]))
    summary = case_summary(build_model(case))
    b = AVE_CASE["bridges"][0]
    L, EI = b["spans"][0], b["E"] * b["I"]
    x = np.array([a["x"] for a in AVE["axles"]])
    P = np.array([a["load"] for a in AVE["axles"]])

    def lines(a):
        a = np.minimum(a, L - a)
        inside = (a > 0)
        return np.where(inside, a * (3 * L * L - 4 * a * a) / (48 * EI), 0.0), np.where(inside, a / 2, 0.0)

    lead = np.arange(0, L + x[-1] + 1e-9, 0.1)  # the static reference's grid: l/10
    w, m = zip(*((P @ lines(s - x)[0], P @ lines(s - x)[1]) for s in lead))
    static = summary["static"]["monitors"]["midspan"]
    assert static["displacement"]["static_max"] == pytest.approx(max(w), rel=1e-6)
    assert static["moment"]["static_max"] == pytest.approx(max(m), rel=1e-6)


def test_hslm_a1_as_axles_gives_the_library_trains_numbers():
    speeds = [60.0, 85.0]
    as_axles = run_sweep(parse_case(axle_case({"name": "A1", "axles": hslm_a1_axles()})), speeds=speeds)
    library = run_sweep(parse_case(axle_case({"library": "HSLM-A1"})), speeds=speeds)
    for quantity, stat in (("displacement", "max"), ("moment", "max"), ("acceleration", "filtered_max_abs")):
        np.testing.assert_allclose(as_axles["monitors"]["midspan"][quantity][stat],
                                   library["monitors"]["midspan"][quantity][stat], rtol=1e-12)
    assert as_axles["train"] == {"kind": "axles", "name": "A1", "models": ["moving_force"], "n_vehicles": 0,
                                 "n_axles": 50, "length": pytest.approx(397.525), "weight": pytest.approx(50 * 170e3)}


def test_an_envelope_may_hold_an_axle_train():
    d = axle_case(None)
    d.pop("train")
    d["trains"] = [{"library": "HSLM-A1"}, AVE_CASE["train"]]
    document = run_sweep(parse_case(d), speeds=[80.0, 93.0, 99.0])
    assert document["envelope"]["trains"] == ["HSLM-A1", "AVE"]
    env = document["monitors"]["midspan"]["displacement"]
    for i in range(3):
        per_train = {t: document["per_train"][t]["monitors"]["midspan"]["displacement"]["max"][i]
                     for t in ("HSLM-A1", "AVE")}
        governing = max(per_train, key=per_train.get)
        assert env["max"][i] == per_train[governing] and env["governing_train"]["max"][i] == governing


@pytest.mark.parametrize("axles, path, words", [
    ([{"x": 1.0, "load": 1e5}, {"x": 3.0, "load": 1e5}], "$.train.axles[0].x", ["first axle", "x = 0"]),
    ([{"x": 0.0, "load": 1e5}, {"x": 3.0, "load": 1e5}, {"x": 2.0, "load": 1e5}], "$.train.axles[2].x",
     ["increase", "axle 2", "axle 1"]),
    ([{"x": 0.0, "load": 1e5}, {"x": 0.0, "load": 1e5}], "$.train.axles[1].x", ["increase"]),
    ([{"x": 0.0, "load": 1e5}, {"x": -3.0, "load": 1e5}], "$.train.axles[1].x", ["greater than or equal to 0"]),
    ([{"x": 0.0, "load": 1e5}, {"x": 3.0, "load": 0.0}], "$.train.axles[1].load", ["greater than 0"]),
    ([{"x": 0.0, "load": 1e5}, {"x": 3.0}], "$.train.axles[1].load", ["required"]),
    ([{"x": 0.0, "load": 1e5, "mass": 3.0}], "$.train.axles[0].mass", ["unknown field"]),
    ([], "$.train.axles", ["at least 1"]),
    ([{"x": float(k), "load": 1e5} for k in range(MAX_AXLES + 1)], "$.train.axles", [f"at most {MAX_AXLES}"]),
])
def test_bad_axles_are_refused_at_the_field(axles, path, words):
    assert_error(axle_case({"axles": axles}), path, *words)


def test_errors_in_a_list_of_trains_name_the_train():
    d = axle_case(None)
    d.pop("train")
    d["trains"] = [{"library": "HSLM-A1"}, {"axles": [{"x": 0.0, "load": 1e5}, {"x": 0.0, "load": 1e5}]}]
    assert_error(d, "$.trains[1].axles[1].x", "increase")


def test_an_axle_train_needs_no_vehicle_and_has_no_car_body():
    d = axle_case(AVE_CASE["train"])
    d["vehicle"] = case_dict("lou2007-verification")["vehicle"]
    assert_error(d, "$.vehicle", "list of axles", "remove the field")
    d = axle_case(AVE_CASE["train"])
    d["monitors"] = d["monitors"] + [{"name": "car", "on": "vehicle", "vehicle": 0, "point": "cg"}]
    assert_error(d, "$.monitors[1].on", "no car body")
