"""Running safety (solver.post.safety): wheel unloading with the 20 Hz filter, contact losses over the bridges,
their place in the results document, the CSV and the code checks."""

import json

import jsonschema
import numpy as np
import pytest
from conftest import case_dict

from solver import build_model, parse_case, run_sweep
from solver.model.vehicles import build_vehicles
from solver.post.measure import Measurements
from solver.post.results import results_csv, results_schema
from solver.post.safety import UNLOADING_FILTER_HZ, running_safety
from solver.sweep import solve_history

BRIDGES = (24.0, 114.0)  # Example 1: 24 m approach, 3 × 30 m


def _history(force, case: dict | None = None) -> tuple[Measurements, object]:
    """Example 1's train (or ``case``'s) at 50 m/s over 3 s (Δt = 1 ms), every wheel at its static load P_h but
    where ``force(t, x, h, P)`` says otherwise."""
    vehicles = build_vehicles(parse_case(case or case_dict("lou2007-ex1-full")))
    time = np.arange(0, 3.0, 1e-3)
    x = 50.0 * time[:, None] + vehicles.offset[None, :]
    contact = np.where((x >= 0) & (x <= 138.0), vehicles.load[None, :], np.nan)
    for h in range(vehicles.n_wheels):
        contact[:, h] = np.where(np.isfinite(contact[:, h]), force(time, x[:, h], h, vehicles.load[h]), np.nan)
    return Measurements(time, {}, contact, x), vehicles


def test_unloading_ratio_reads_the_force_filtered_at_20_hz_and_keeps_the_raw_one():
    """Wheel 0 unloads by 0.3 P at 5 Hz and by 0.25 P at 200 Hz: the 20 Hz low-pass keeps the first
    (|H|² = 1/(1 + (5/20)^8) = 0.99998) and removes the second (|H|² = 1e-8), so ΔP/P = 0.3 filtered and
    (P − min R)/P up to 0.55 raw (0.54 at the samples); the other wheels carry P_h (ratio 0)."""
    def force(t, x, h, P):
        return P * (1 - 0.3 * np.sin(2 * np.pi * 5 * t) - 0.25 * np.sin(2 * np.pi * 200 * t)) if h == 0 else P + 0 * t

    m, vehicles = _history(force)
    out = running_safety(m, vehicles, *BRIDGES)
    P = vehicles.load[0]
    over = (m.wheel_x[:, 0] >= BRIDGES[0]) & (m.wheel_x[:, 0] <= BRIDGES[1])
    raw = float(np.max((P - m.contact[over, 0]) / P))
    assert UNLOADING_FILTER_HZ == 20.0
    assert out["unloading_ratio_raw"] == pytest.approx(raw, rel=1e-12) and 0.53 < raw <= 0.55
    assert out["unloading_ratio"] == pytest.approx(0.3, abs=0.003)
    assert out["max_contact_force"] == pytest.approx(float(np.max(m.contact[over, 0])), rel=1e-12)
    assert out["contact_loss_time"] == 0.0 and out["contact_losses"] == []


def test_a_contact_loss_over_a_bridge_is_reported_with_wheel_place_and_duration():
    """Wheel 5 (vehicle 1) lifts for 30 ms at x = 60 m (over the bridges) and for 10 ms at x = 10 m (on the
    approach, not counted); wheel 0 touches zero for 5 ms at x = 100 m."""
    def force(t, x, h, P):
        out = P + 0 * t
        if h == 5:
            out = np.where((x >= 60.0) & (x < 61.5 - 1e-9), -1.0, out)
            out = np.where((x >= 10.0) & (x < 10.5 - 1e-9), -1.0, out)
        if h == 0:
            out = np.where((x >= 100.0) & (x < 100.25 - 1e-9), 0.0, out)
        return out

    m, vehicles = _history(force)
    out = running_safety(m, vehicles, *BRIDGES)
    assert out["contact_loss_count"] == 2
    assert out["contact_loss_time"] == pytest.approx(0.035, abs=1.01e-3)
    longest, shorter = out["contact_losses"]
    assert longest["wheel"] == 5 and longest["vehicle"] == int(vehicles.wheel_vehicle[5]) == 1
    assert longest["x"] == pytest.approx(60.0, abs=0.05) and longest["duration"] == pytest.approx(0.030, abs=1.01e-3)
    assert shorter["wheel"] == 0 and shorter["x"] == pytest.approx(100.0, abs=0.05)
    assert out["unloading_ratio_raw"] == pytest.approx(1 + 1 / vehicles.load[5], rel=1e-12)


def test_each_wheel_is_unloaded_from_its_own_static_load():
    """L1 = 8 m, L2 = 9.5 m: the rear bogie's wheels carry P_r = (m_w + m_t/2 + m_c/2 · L2/(L1+L2)) g, the front
    bogie's P_f with L1 in place of L2 (eq. 28).  Every wheel at the same force R = 0.9 (P_r + P_f)/2 is unloaded
    by (P_r − R)/P_r on the heavier rear bogie: one P for all would give (P̄ − R)/P̄ = 0.1."""
    d = case_dict("lou2007-ex1-full")
    d["vehicle"]["geometry"].update(L1=8.0, L2=9.5)
    vehicles = build_vehicles(parse_case(d))
    g, v = 9.81, d["vehicle"]
    m_w, m_t, m_c = v["wheelset"]["mass"], v["bogie"]["mass"], v["car_body"]["mass"]
    P_r, P_f = ((m_w + m_t / 2 + m_c / 2 * L / 17.5) * g for L in (9.5, 8.0))
    assert sorted(set(np.round(vehicles.load, 3))) == pytest.approx(sorted((P_f, P_r)), rel=1e-8)
    R = 0.9 * (P_r + P_f) / 2
    m, vehicles = _history(lambda t, x, h, P: R + 0 * t, d)
    out = running_safety(m, vehicles, *BRIDGES)
    assert out["unloading_ratio_raw"] == pytest.approx((P_r - R) / P_r, rel=1e-12)
    assert out["unloading_ratio"] == pytest.approx((P_r - R) / P_r, rel=1e-9)  # a constant passes the filter
    assert out["unloading_ratio"] > 0.1 + 1e-3


@pytest.fixture(scope="module")
def example1():
    d = case_dict("lou2007-ex1-full")
    d["analysis"]["speeds"] = {"start": 60.0, "stop": 100.0, "step": 40.0}
    d["checks"] = {"design_speed": 90.0}
    return d


def test_example_1_unloading_equals_p_minus_the_smallest_force_over_the_bridges(example1):
    """Rigid contact (the paper's): the raw unloading ratio of the document is (P − min R)/P of the contact
    history over the bridges, P = 134.8 kN on every wheel (L1 = L2); the filtered one is smaller."""
    case = parse_case(example1)
    doc = run_sweep(case)
    jsonschema.validate(doc, results_schema())
    model = build_model(case)
    P = model.vehicles.load
    assert np.allclose(P, P[0]) and P[0] == pytest.approx(134_765, rel=1e-4)
    safety = doc["running_safety"]
    for i, speed in enumerate(doc["speeds"]):
        m = solve_history(model, speed)
        over = np.isfinite(m.contact) & (m.wheel_x >= BRIDGES[0] - 1e-9) & (m.wheel_x <= BRIDGES[1] + 1e-9)
        assert safety["unloading_ratio_raw"][i] == pytest.approx((P[0] - m.contact[over].min()) / P[0], rel=1e-9)
        assert safety["max_contact_force"][i] == pytest.approx(m.contact[over].max(), rel=1e-12)
        assert safety["max_contact_force"][i] == doc["contact"]["max_force"][i]
        assert 0 < safety["unloading_ratio"][i] < safety["unloading_ratio_raw"][i]
    assert safety["contact_loss_time"] == [0.0, 0.0] and safety["contact_losses"] == []
    # at 60 m/s (docs/theory.md): 0.098 raw, a tenth of it filtered (the raw force carries the mesh's jumps)
    assert safety["unloading_ratio_raw"][0] == pytest.approx(0.09796, rel=1e-3)
    assert safety["unloading_ratio"][0] == pytest.approx(0.00951, rel=1e-2)
    header = results_csv(doc).splitlines()[0].split(",")
    assert "running_safety.unloading_ratio [-]" in header and "running_safety.contact_loss_time [s]" in header
    unloading = next(it for it in doc["checks"]["items"] if it["id"] == "wheel_unloading")
    assert unloading["limit"] == 0.6 and unloading["status"] == "pass"
    assert unloading["value"] == max(safety["unloading_ratio"])
    assert unloading["raw_value"] == max(safety["unloading_ratio_raw"])
    loss = next(it for it in doc["checks"]["items"] if it["id"] == "contact_loss")
    assert loss["status"] == "pass" and loss["value"] == 0.0 and loss["limit"] == 0.0


def test_unloading_check_fails_below_its_limit_and_moving_forces_have_no_running_safety(example1):
    d = json.loads(json.dumps(example1))
    d["analysis"]["time_steps"] = 300
    doc = run_sweep(parse_case(d))
    value = max(doc["running_safety"]["unloading_ratio"])
    d["checks"]["unloading_ratio_limit"] = 0.99 * value
    doc = run_sweep(parse_case(d))
    item = next(it for it in doc["checks"]["items"] if it["id"] == "wheel_unloading")
    assert item["status"] == "fail" and item["value"] == value and not doc["checks"]["passed"]
    d["vehicle"]["model"] = "moving_force"
    d["monitors"] = [m for m in d["monitors"] if m["on"] != "vehicle"]
    doc = run_sweep(parse_case(d))
    jsonschema.validate(doc, results_schema())
    assert doc["running_safety"] is None
    for check_id in ("wheel_unloading", "contact_loss"):
        item = next(it for it in doc["checks"]["items"] if it["id"] == check_id)
        assert item["status"] == "not_applicable" and "moving forces" in item["reason"]
    assert "running_safety" not in results_csv(doc)


def test_an_envelope_takes_the_running_safety_of_the_trains_that_have_it():
    """Full vehicles and moving forces over the verification span: the envelope's running safety is the full
    vehicles' (the moving forces have none), named as the governing train, and its check reads it."""
    d = case_dict("lou2007-verification")
    d.pop("train"), d.pop("vehicle")
    d["trains"] = [{"library": "lou2007-table1", "model": model} for model in ("full", "moving_force")]
    d["analysis"]["time_steps"] = 300
    d["checks"] = {"design_speed": 90.0}
    doc = run_sweep(parse_case(d), speeds=[90.0, 96.0])
    jsonschema.validate(doc, results_schema())
    full, forces = doc["per_train"]["lou2007-table1"], doc["per_train"]["lou2007-table1#1"]
    assert forces["running_safety"] is None and full["running_safety"] is not None
    safety = doc["running_safety"]
    for key in ("unloading_ratio", "unloading_ratio_raw", "max_contact_force", "contact_loss_time"):
        assert safety[key] == full["running_safety"][key]
    assert safety["governing_train"]["unloading_ratio"] == ["lou2007-table1"] * 2
    item = next(it for it in doc["checks"]["items"] if it["id"] == "wheel_unloading")
    assert item["value"] == max(safety["unloading_ratio"]) and item["train"] == "lou2007-table1"
