"""Code checks (solver.post.checks): the deck-acceleration filter, limits, governing speed, pass/fail."""


import jsonschema
import numpy as np
import pytest
import scipy.signal
from conftest import case_dict

from solver import CaseError, build_model, case_summary, parse_case, results_document, run_sweep
from solver.model.modes import filter_cutoff_hz
from solver.post.checks import COMFORT_LIMIT, DECK_ACCELERATION_LIMIT, evaluate_checks, summary_lines
from solver.post.results import results_schema
from solver.post.signal import butterworth_sos, lowpass, sosfiltfilt

SCHEMA = results_schema()


def by_id(checks: dict, check_id: str) -> dict:
    return next(it for it in checks["items"] if it["id"] == check_id)


def test_lowpass_removes_a_sine_above_the_cutoff_and_keeps_one_below():
    dt, fc = 1e-3, 45.0
    t = np.arange(0, 4, dt)
    below, above = np.sin(2 * np.pi * 20 * t), np.sin(2 * np.pi * 120 * t)
    inner = slice(500, -500)  # away from the ends of the record
    assert np.abs(lowpass(above, dt, fc))[inner].max() < 0.005  # |H|² = 1/(1 + (120/45)^8) = 0.0004
    kept = lowpass(below, dt, fc)
    assert np.abs(kept - below)[inner].max() < 0.01  # |H|² = 0.9985 at 20 Hz, no phase shift
    mixed = lowpass(below + above, dt, fc)
    assert abs(np.abs(mixed[inner]).max() - 1.0) < 0.01


def test_lowpass_at_the_cutoff_is_minus_6_db_and_leaves_a_coarse_record_alone():
    dt, fc = 1e-3, 45.0
    t = np.arange(0, 4, dt)
    y = lowpass(np.sin(2 * np.pi * fc * t), dt, fc)
    assert np.abs(y[1000:-1000]).max() == pytest.approx(0.5, rel=0.01)  # forward and backward: |H|² = 1/2
    x = np.sin(2 * np.pi * 20 * t[::20])  # Δt = 20 ms: Nyquist 25 Hz below the cut-off
    assert np.array_equal(lowpass(x, 20e-3, fc), x)


@pytest.mark.parametrize("order", [2, 4, 6])
@pytest.mark.parametrize("wn", [0.02, 0.09, 0.3, 0.8])
def test_filter_is_scipys_butterworth_and_sosfiltfilt(order, wn):
    """The project's own design and zero-phase filtering (no scipy.signal import) equal scipy's: the same poles
    and gain, and the same filtered series to rounding."""
    sos = butterworth_sos(order, wn)
    b, a = scipy.signal.sos2tf(sos)  # the cascade's transfer function: poles, zeros and gain at once
    b_ref, a_ref = scipy.signal.butter(order, wn)
    for got, want in ((b, b_ref), (a, a_ref)):
        assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    x = np.random.default_rng(7).standard_normal(3000).cumsum()
    padlen = 3 * (2 * len(sos) + 1)
    want = scipy.signal.sosfiltfilt(sos, x, padlen=padlen)
    assert np.abs(sosfiltfilt(sos, x, padlen) - want).max() <= 1e-12 * np.abs(want).max()


def test_cutoff_rule():
    assert filter_cutoff_hz([5.0, 20.0, 45.0]) == 45.0  # f3
    assert filter_cutoff_hz([2.0, 8.0, 18.0]) == 30.0  # 30 Hz
    assert filter_cutoff_hz([25.0, 100.0, 225.0]) == 225.0
    assert filter_cutoff_hz([40.0]) == 60.0  # 1.5 f1


def _verification(checks=None, speeds=(20.0, 100.0, 10.0)):
    d = case_dict("lou2007-verification")
    d["analysis"]["time_steps"] = 600
    d["analysis"]["speeds"] = dict(zip(("start", "stop", "step"), speeds))
    if checks is not None:
        d["checks"] = checks
    return d


@pytest.fixture(scope="module")
def checked():
    case = parse_case(_verification({"design_speed": 70.0}))
    return case, run_sweep(case)


def test_document_records_the_filter_and_keeps_raw_peaks(checked):
    case, doc = checked
    jsonschema.validate(doc, SCHEMA)
    acc = doc["monitors"]["bridge_mid"]["acceleration"]
    f_hz = doc["bridge_modes"][0]["frequency_hz"]
    assert acc["filter_cutoff_hz"] == pytest.approx(max(30.0, 1.5 * f_hz[0], f_hz[2]))
    assert doc["acceleration_filter"]["order"] == 4 and doc["acceleration_filter"]["zero_phase"]
    assert len(acc["filtered_max_abs"]) == len(acc["max_abs"]) == len(doc["speeds"])
    assert all(0 < f <= 1.05 * r for f, r in zip(acc["filtered_max_abs"], acc["max_abs"]))
    assert any(f < 0.99 * r for f, r in zip(acc["filtered_max_abs"], acc["max_abs"]))  # something is removed


def test_checks_govern_at_the_arg_max_within_1_2_design_speed(checked):
    case, doc = checked
    checks = doc["checks"]
    speeds = np.array(doc["speeds"])
    inside = speeds <= 1.2 * 70.0 + 1e-9
    assert checks["max_speed"] == pytest.approx(84.0) and checks["speeds_checked"] == inside.sum() == 7
    items = {it["id"]: it for it in checks["items"]}
    e = doc["monitors"]["bridge_mid"]
    filtered = np.array(e["acceleration"]["filtered_max_abs"])
    acc = items["deck_acceleration"]
    assert filtered.argmax() > np.flatnonzero(inside).max()  # the largest peak of the sweep is outside the range...
    assert acc["speed"] == speeds[inside][filtered[inside].argmax()]  # ...so it does not govern
    assert acc["value"] == filtered[inside].max() and acc["limit"] == DECK_ACCELERATION_LIMIT["ballasted"] == 3.5
    assert acc["raw_value"] == max(np.array(e["acceleration"]["max_abs"])[inside])
    dmf = np.array(e["displacement"]["dmf"])
    phi = items["dynamic_enhancement_displacement"]
    assert phi["value"] == pytest.approx(dmf[inside].max() - 1) and phi["speed"] == speeds[inside][dmf[inside].argmax()]
    assert phi["status"] == "reported" and phi["passed"] is None
    defl = items["deck_deflection"]
    assert defl["limit"] == pytest.approx(32.0 / 600)
    assert defl["value"] == max(np.array(e["displacement"]["max"])[inside])
    assert items["car_body_acceleration"]["status"] == "not_applicable"  # no vehicle monitor in this case
    assert "vehicle monitor" in items["car_body_acceleration"]["reason"]
    assert checks["passed"] is True
    assert all(it["status"] in ("pass", "reported", "not_applicable") for it in items.values())


def test_a_check_fails_when_its_limit_is_below_the_value(checked):
    case, doc = checked
    items = {it["id"]: it for it in doc["checks"]["items"]}
    a, phi = items["deck_acceleration"]["value"], items["dynamic_enhancement_moment"]["value"]
    tight = parse_case(_verification({"design_speed": 70.0, "deck_acceleration_limit": 0.99 * a,
                                      "dynamic_enhancement_limit": 0.99 * phi, "deflection_span_ratio": 1e4}))
    out = {it["id"]: it for it in evaluate_checks(tight, doc)["items"]}
    assert out["deck_acceleration"]["status"] == "fail" and out["deck_acceleration"]["passed"] is False
    assert out["dynamic_enhancement_moment"]["status"] == "fail"
    assert out["deck_deflection"]["status"] == "fail"  # L/10000 = 3.2 mm, below the ~5 mm peak
    assert evaluate_checks(tight, doc)["passed"] is False
    loose = parse_case(_verification({"design_speed": 70.0, "deck_acceleration_limit": 1.01 * a,
                                      "track": "direct_fastening"}))
    assert evaluate_checks(loose, doc)["items"][0]["status"] == "pass"
    direct = parse_case(_verification({"design_speed": 70.0, "track": "direct_fastening"}))
    assert evaluate_checks(direct, doc)["items"][0]["limit"] == 5.0
    lines = summary_lines(evaluate_checks(tight, doc))
    assert len(lines) == 7 and lines[0].startswith("deck_acceleration:")
    assert lines[0].endswith("fail [EN 1990 A2.4.4.2.1(4)P]")


def test_a_sweep_short_of_1_2_design_speed_is_noted(checked):
    case, doc = checked
    far = parse_case(_verification({"design_speed": 90.0}))
    out = evaluate_checks(far, doc)
    assert out["max_speed"] == pytest.approx(108.0) and "below 1.2 × v_d" in out["notes"][0]


def test_car_body_comfort_with_real_vehicles_and_not_with_moving_forces():
    d = case_dict("lou2007-ex1-full")
    d["analysis"]["time_steps"] = 300
    d["analysis"]["speeds"] = {"start": 60.0, "stop": 80.0, "step": 20.0}
    d["checks"] = {"design_speed": 70.0, "comfort": "good"}
    doc = run_sweep(parse_case(d))
    item = by_id(doc["checks"], "car_body_acceleration")
    vehicle = {n: e for n, e in doc["monitors"].items() if e["on"] == "vehicle"}
    assert vehicle and item["limit"] == COMFORT_LIMIT["good"] == 1.3
    best = max((e["acceleration"]["max_abs"][i], n, i) for n, e in vehicle.items() for i in range(2))
    assert item["value"] == best[0] and item["monitor"] == best[1] and item["speed"] == doc["speeds"][best[2]]
    assert item["status"] == ("pass" if best[0] <= 1.3 else "fail")
    d["vehicle"]["model"] = "moving_force"
    d["monitors"] = [m for m in d["monitors"] if m["on"] != "vehicle"]
    doc = run_sweep(parse_case(d))
    item = by_id(doc["checks"], "car_body_acceleration")
    assert item["status"] == "not_applicable" and "moving forces" in item["reason"]


def test_checks_field_is_validated_and_optional():
    d = _verification()
    assert parse_case(d).checks is None
    for bad, path in (({"design_speed": -1.0}, "$.checks.design_speed"),
                      ({"design_speed": 80.0, "track": "slab"}, "$.checks.track"),
                      ({"design_speed": 80.0, "comfort_level": 1.0}, "$.checks.comfort_level")):
        with pytest.raises(CaseError) as err:
            parse_case(_verification(bad))
        assert [e["path"] for e in err.value.errors] == [path]


def test_old_cases_give_identical_numbers_with_the_filter_added():
    """The filter adds keys; it changes no number the document had (same sweep with and without checks)."""
    plain = run_sweep(parse_case(_verification(speeds=(40.0, 60.0, 20.0))))
    with_checks = run_sweep(parse_case(_verification({"design_speed": 50.0}, speeds=(40.0, 60.0, 20.0))))
    assert "checks" not in plain and "checks" in with_checks
    for document in (plain, with_checks):  # the case differs by its checks block
        for key in ("checks", "case", "case_sha256"):
            document.pop(key, None)
    assert plain == with_checks


def test_partial_results_with_no_speed_yet_leave_the_checks_not_evaluated():
    """A job cancelled before its first speed is stored still has a results document (``?partial=true``)."""
    case = parse_case(case_dict("ave-20m-simple-span"))
    document = results_document(case, case_summary(build_model(case)), [])
    statuses = {item["id"]: item["status"] for item in document["checks"]["items"]}
    assert statuses["deck_acceleration"] == statuses["deck_deflection"] == "not_evaluated"
    assert document["checks"]["speeds_checked"] == 0
