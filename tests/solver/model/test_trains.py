"""Train library and consists (issue 5): HSLM-A1 … A10 against EN 1991-2's table and the axle list of
``examples/data/hslm-a.json``, the paper's Table 1 train, user-defined consists of different vehicles,
their validation, and the generalised vehicle blocks (Woodbury equals direct on a mixed consist; a
consist of identical vehicles gives the old numbers)."""

import copy
import json

import jsonschema
import numpy as np
import pytest
from conftest import ROOT, case_dict

from solver import build_model, parse_case, run_sweep, solve_speed
from solver.case.describe import describe_train
from solver.case.library import HSLM_A, hslm_a_axles
from solver.case.size import GRAVITY as G
from solver.model.trains import train_layout
from solver.post.results import results_schema
from tests.solver.case.test_case_validation import assert_error
from tests.solver.solve.test_paths_agree import assert_paths_agree

HSLM_DATA = json.loads((ROOT / "examples" / "data" / "hslm-a.json").read_text())["trains"]
SCHEMA = results_schema()
VEHICLE = case_dict("lou2007-verification")["vehicle"]


def with_train(train: dict, name: str = "lou2007-verification", time_steps: int = 400, **changes) -> dict:
    """Shipped case ``name`` with ``train`` in place of its vehicle and train."""
    d = copy.deepcopy(case_dict(name))
    d.pop("vehicle")
    d["train"] = train
    d["analysis"]["time_steps"] = time_steps
    d.update(changes)
    return d


def vehicle(**changes) -> dict:
    v = copy.deepcopy(VEHICLE)
    v.update(changes)
    return v


# --- HSLM-A --------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(HSLM_A, key=lambda n: int(n[6:])))
def test_hslm_a_matches_the_standard_and_the_axle_list(name):
    N, D, d, P = HSLM_A[name]
    ref = HSLM_DATA[name]
    assert (ref["N"], ref["D"], ref["d"], ref["P"]) == (N, D, d, P)
    x = np.array(hslm_a_axles(N, D, d))
    assert len(x) == 2 * N + 14 == len(ref["axle_positions"])
    np.testing.assert_allclose(x, ref["axle_positions"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(x[:4], [0.0, 3.0, 14.0, 17.0])  # power car
    assert x[4] - x[3] == pytest.approx(3.525) and x[5] - x[4] == pytest.approx(d)
    assert x[-1] == pytest.approx(37.525 + (N + 2) * D)  # symmetric: the coupling 18.7625 m in from each end
    np.testing.assert_allclose(x[-1] - x[::-1], x, atol=1e-9)

    case = parse_case(with_train({"library": name}))
    veh = build_model(case).vehicles
    np.testing.assert_allclose(-veh.offset, ref["axle_positions"], atol=1e-9)
    assert veh.n_dof == 0 and np.all(veh.load == P) and veh.load.sum() == pytest.approx((2 * N + 14) * P)
    assert np.all(veh.wheel_block == -1) and np.all(veh.bogie_y == -1) and not veh.m_w.any()
    assert case.consist().length == pytest.approx(ref["axle_positions"][-1])


def test_hslm_a1_is_50_axles_over_397_525_m():
    x = hslm_a_axles(*HSLM_A["HSLM-A1"][:3])
    assert len(x) == 50 and x[-1] == pytest.approx(397.525, abs=1e-12)


def test_hslm_train_runs_as_moving_forces_and_the_paths_agree():
    d = with_train({"library": "HSLM-A4"}, time_steps=300)
    model = build_model(parse_case(d))
    assert model.passage_length == pytest.approx(32.0 + HSLM_DATA["HSLM-A4"]["axle_positions"][-1])
    assert_paths_agree(d)


def test_hslm_static_reference_is_the_sum_of_axle_influence_lines():
    """Midspan static deflection under the train = max over positions of Σ P·δ(x_i) with the simply
    supported beam's influence line δ(a) = a(3L² − 4a²)/(48EI) for a ≤ L/2 (Maxwell)."""
    from solver import case_summary

    d = with_train({"library": "HSLM-A1"})
    d["mesh"]["element_length"] = 0.4
    case = parse_case(d)
    summary = case_summary(build_model(case))
    b = d["bridges"][0]
    L, EI = b["spans"][0], b["E"] * b["I"]
    x = np.array(HSLM_DATA["HSLM-A1"]["axle_positions"])
    P = HSLM_A["HSLM-A1"][3]

    def influence(a):
        a = np.minimum(a, L - a)
        return np.where((a > 0), a * (3 * L * L - 4 * a * a) / (48 * EI), 0.0)

    lead = np.arange(0, L + x[-1], 0.04)
    expected = max(P * influence(s - x).sum() for s in lead)
    got = summary["static"]["monitors"]["bridge_mid"]["displacement"]["static_max"]
    assert got == pytest.approx(expected, rel=1e-9)  # Hermite elements are exact at the nodes
    assert summary["train"] == {"kind": "library", "library": "HSLM-A1", "models": ["moving_force"],
                                "n_vehicles": 0, "n_axles": 50, "length": pytest.approx(397.525),
                                "weight": pytest.approx(50 * P)}


def test_hslm_refuses_a_vehicle_block_a_model_and_vehicle_monitors():
    assert_error(dict(with_train({"library": "HSLM-A1"}), vehicle=vehicle()), "$.vehicle", "would not be used")
    assert_error(with_train({"library": "HSLM-A1", "model": "full"}), "$.train.model", "moving axle forces")
    assert_error(with_train({"library": "HSLM-A1", "n_vehicles": 3}), "$.train.n_vehicles", "fixed composition")
    assert_error(with_train({"library": "HSLM-A11"}), "$.train.library", "HSLM-A10")
    d = with_train({"library": "HSLM-A2"})
    d["monitors"].append({"name": "car", "on": "vehicle", "vehicle": 0, "point": "cg"})
    assert_error(d, "$.monitors[1].on", "moving forces have no car body")


def test_hslm_default_monitors_have_no_car_body():
    d = with_train({"library": "HSLM-A1"})
    d.pop("monitors")
    names = [m.name for m in build_model(parse_case(d)).monitors]
    assert names == ["bridge_b0_s0"]


# --- the paper's Table 1 train ---------------------------------------------------


@pytest.mark.parametrize("model", ["full", "half", "moving_force"])
def test_table1_library_train_is_the_verification_train(model):
    explicit = case_dict("lou2007-verification")
    explicit["vehicle"]["model"] = model
    explicit["analysis"]["time_steps"] = 400
    library = with_train({"library": "lou2007-table1", "model": model}, time_steps=400)
    a, b = build_model(parse_case(explicit)), build_model(parse_case(library))
    for key in ("offset", "load", "m_w", "k_p", "c_p", "bogie_y", "bogie_theta", "arm"):
        np.testing.assert_array_equal(getattr(a.vehicles, key), getattr(b.vehicles, key))
    assert solve_speed(a, 96.0) == solve_speed(b, 96.0)
    layout = train_layout(parse_case(library))
    assert layout.n_vehicles == 5 and layout.length == 114.0  # 4 × 23.5 + 20 m (theory.md)
    P = (1780.0 + 3040.0 / 2 + 41750.0 / 4) * G
    assert b.vehicles.load.sum() == pytest.approx(20 * P) == pytest.approx(2_695_297.5)


def test_table1_takes_the_number_of_vehicles():
    case = parse_case(with_train({"library": "lou2007-table1", "n_vehicles": 2}))
    assert train_layout(case).n_vehicles == 2 and train_layout(case).cars[0].model == "full"
    assert_error(with_train({"library": "lou2007-table1", "n_vehicles": 0}), "$.train.n_vehicles", "greater than")


# --- consists ----------------------------------------------------------------------


def test_one_group_of_identical_vehicles_gives_the_old_numbers_exactly():
    old = case_dict("lou2007-ex1-half")
    old["analysis"]["time_steps"] = 400
    new = copy.deepcopy(old)
    new["train"] = {"vehicles": [dict(new.pop("vehicle"), Ld=old["train"]["Ld"], count=old["train"]["n_vehicles"])]}
    a, b = build_model(parse_case(old)), build_model(parse_case(new))
    assert a.passage_length == b.passage_length
    for path in ("woodbury", "direct"):
        assert solve_speed(a, 70.0, path) == solve_speed(b, 70.0, path)


def test_identical_vehicles_listed_one_by_one_give_the_old_numbers():
    old = case_dict("lou2007-verification")
    old["analysis"]["time_steps"] = 400
    v, Ld = old["vehicle"], old["train"]["Ld"]
    new = with_train({"vehicles": [dict(v, Ld=Ld)] * 4 + [v]})
    a, b = solve_speed(build_model(parse_case(old)), 96.0), solve_speed(build_model(parse_case(new)), 96.0)
    assert a == b  # d = 23.5 m: every offset is exact in binary, so even the sums agree to the bit


POWER_CAR = vehicle(car_body={"mass": 55000.0, "pitch_inertia": 2.6e6}, bogie={"mass": 3400.0, "pitch_inertia": 4200.0},
                    wheelset={"mass": 2000.0}, primary={"stiffness": 2.0e6, "damping": 5.0e4},
                    secondary={"stiffness": 8.0e5, "damping": 1.0e5}, geometry={"L1": 7.0, "L2": 6.0, "Lt": 1.5})
MIXED = [dict(POWER_CAR, Ld=5.0), vehicle(Ld=6.0, count=2), vehicle(model="half", Ld=6.5),
         vehicle(model="moving_force", Ld=6.0), dict(POWER_CAR, geometry={"L1": 6.0, "L2": 7.0, "Lt": 1.5})]
MIXED_MONITORS = [{"name": "bridge_mid", "on": "bridge", "x": 16.0},
                  {"name": "power_front", "on": "vehicle", "vehicle": 0, "point": "front_bogie"},
                  {"name": "coach_cg", "on": "vehicle", "vehicle": 2, "point": "cg"},
                  {"name": "half_rear", "on": "vehicle", "vehicle": 3, "point": "rear_bogie"},
                  {"name": "power_last", "on": "vehicle", "vehicle": -1, "point": "rear_bogie"}]


def test_mixed_consist_layout():
    case = parse_case(with_train({"vehicles": MIXED}, monitors=MIXED_MONITORS))
    veh = build_model(case).vehicles
    assert veh.n_vehicles == 6 and veh.n_dof == 6 * 5 and veh.model == "mixed"
    np.testing.assert_array_equal(veh.wheel_vehicle, np.repeat(np.arange(6), 4))
    np.testing.assert_array_equal(veh.wheel_block, np.repeat([0, 1, 2, 3, -1, 4], 4))
    np.testing.assert_array_equal(veh.vehicle_dof, [0, 6, 12, 18, -1, 24])
    # front axle of vehicle k+1 = rear bogie centre of k − Ld + L_t(k+1)
    o = veh.offset.reshape(6, 4)
    np.testing.assert_allclose(o[0], [-16.0, -13.0, -3.0, 0.0])
    np.testing.assert_allclose(o[1, 3], -14.5 - 5.0 + 1.25)
    np.testing.assert_allclose(o[2, 3] - o[1, 3], -(8.75 + 8.75 + 6.0))
    lengths = [13.0 + 3.0, 20.0, 20.0, 20.0, 20.0, 16.0]
    gaps = [5.0 - 1.5 - 1.25, 6.0 - 2.5, 6.0 - 2.5, 6.5 - 2.5, 6.0 - 1.25 - 1.5]
    assert case.consist().length == pytest.approx(sum(lengths) + sum(gaps)) == pytest.approx(-o.min())
    assert veh.load.sum() == pytest.approx(G * sum(4 * c["wheelset"]["mass"] + 2 * c["bogie"]["mass"]
                                                   + c["car_body"]["mass"]
                                                   for c in [POWER_CAR, VEHICLE, VEHICLE, VEHICLE, VEHICLE, POWER_CAR]))
    assert np.all(veh.m_w[16:20] == 0) and np.all(veh.bogie_y[16:20] == -1)  # the moving-force coach


@pytest.mark.parametrize("base", ["lou2007-verification", "lou2007-ex2-simple-spans"])
def test_woodbury_equals_direct_on_a_mixed_consist(base):
    monitors = MIXED_MONITORS if base == "lou2007-verification" else \
        [{"name": "bridge_mid", "on": "bridge", "x": 39.0},
         {"name": "rail_mid", "on": "rail", "x": 39.0}] + MIXED_MONITORS[1:]
    assert_paths_agree(with_train({"vehicles": MIXED}, name=base, monitors=monitors))


def test_consist_default_monitors_skip_a_moving_force_end():
    d = with_train({"vehicles": [vehicle(model="moving_force", Ld=6.0), vehicle()]})
    d.pop("monitors")
    names = [m.name for m in build_model(parse_case(d)).monitors]
    assert names == ["bridge_b0_s0", "car_last_cg"]


@pytest.mark.parametrize("edit, path, words", [
    (lambda t: t["vehicles"][0].pop("Ld"), "$.train.vehicles[0].Ld", ("needs ld",)),
    (lambda t: t["vehicles"][1].update(count=2), "$.train.vehicles[1].Ld", ("needs ld",)),  # repeats need Ld too
    (lambda t: t["vehicles"][0].update(Ld=2.4), "$.train.vehicles[0].Ld", ("half axle bases", "1.25")),
    (lambda t: t["vehicles"][1]["car_body"].update(mass=-1.0), "$.train.vehicles[1].car_body.mass",
     ("greater than 0",)),
    (lambda t: t["vehicles"][1].update(model="bicycle"), "$.train.vehicles[1]", ("full", "half", "moving_force")),
    (lambda t: t["vehicles"][1].update(colour="red"), "$.train.vehicles[1].colour", ("unknown field",)),
    (lambda t: t["vehicles"][0]["car_body"].pop("pitch_inertia"), "$.train.vehicles[0].car_body.pitch_inertia",
     ("pitch inertia",)),
    (lambda t: t.update(vehicles=[]), "$.train.vehicles", ("at least 1",)),
])
def test_consist_validation(edit, path, words):
    train = {"vehicles": [vehicle(Ld=6.0), vehicle()]}
    edit(train)
    assert_error(with_train(train), path, *words)


def test_consist_vehicle_monitors_are_checked():
    train = {"vehicles": [vehicle(Ld=6.0, count=2), vehicle(model="moving_force")]}
    bad = [{"name": "m", "on": "vehicle", "vehicle": 3, "point": "cg"}]
    assert_error(with_train(train, monitors=bad), "$.monitors[0].vehicle", "3 vehicles")
    bad = [{"name": "m", "on": "vehicle", "vehicle": -1, "point": "cg"}]
    assert_error(with_train(train, monitors=bad), "$.monitors[0].vehicle", "moving force")
    good = [{"name": "m", "on": "vehicle", "vehicle": 1, "point": "cg"}]
    parse_case(with_train(train, monitors=good))


def test_train_forms_and_the_vehicle_block():
    d = case_dict("lou2007-verification")
    d.pop("vehicle")
    assert_error(d, "$.vehicle", "required", "n_vehicles")
    assert_error(dict(case_dict("lou2007-verification"), train="HSLM-A1"), "$.train", "library")
    d = dict(with_train({"vehicles": [vehicle()]}), vehicle=vehicle())
    assert_error(d, "$.vehicle", "would not be used")


def test_library_train_sweep_in_a_pool_and_the_results_document():
    """A library train through run_sweep with two workers (the case goes to the pool as JSON)."""
    d = with_train({"library": "HSLM-A3"}, time_steps=200)
    d["analysis"]["speeds"] = {"start": 60.0, "stop": 64.0, "step": 2.0}
    case = parse_case(d)
    doc = run_sweep(case, workers=2)
    jsonschema.validate(doc, SCHEMA)
    assert doc["speeds"] == [60.0, 62.0, 64.0]
    assert doc["train"]["library"] == "HSLM-A3" and doc["train"]["n_axles"] == 46
    single = run_sweep(case, workers=1)
    assert single["monitors"] == doc["monitors"]
    assert parse_case(case.model_dump_json()) == case


def test_one_line_descriptions():
    assert describe_train(parse_case(case_dict("lou2007-verification"))) == "5 × full vehicle"
    assert describe_train(parse_case(with_train({"library": "HSLM-A1"}))) == "HSLM-A1 (50 moving axle forces)"
    assert describe_train(parse_case(with_train({"library": "lou2007-table1", "model": "half"}))) == \
        "5 × half lou2007-table1 vehicle"
    assert describe_train(parse_case(with_train({"vehicles": MIXED}, monitors=MIXED_MONITORS))) == \
        "consist of 6 vehicles (full, half, moving_force)"
