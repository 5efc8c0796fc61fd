"""Several trains over one structure: per-train documents and their envelope (solver.post.envelope)."""

import json

import jsonschema
import pytest

from solver import CaseError, parse_case, results_csv, run_sweep
from solver.case import HSLM_A
from solver.post.results import results_schema
from tests.solver.solve.test_modal_path import span_case

SCHEMA = results_schema()
TRAINS = ["HSLM-A1", "HSLM-A4", "HSLM-A9"]


def several(trains=TRAINS, **extra) -> dict:
    d = span_case("modal", **extra)
    del d["train"]
    d["trains"] = [{"library": t} for t in trains]
    d["analysis"]["speeds"] = {"start": 60.0, "stop": 100.0, "step": 5.0}
    return d


@pytest.fixture(scope="module")
def envelope():
    d = several()
    d["checks"] = {"design_speed": 80.0}
    return d, run_sweep(parse_case(d))


def test_envelope_is_the_max_over_trains_with_the_governing_train(envelope):
    _, doc = envelope
    jsonschema.validate(doc, SCHEMA)
    assert doc["envelope"]["trains"] == TRAINS and list(doc["per_train"]) == TRAINS
    n = len(doc["speeds"])
    assert n == 9
    for q, stat, pick in (("displacement", "max", max), ("displacement", "min", min), ("moment", "max", max),
                          ("acceleration", "max_abs", max), ("acceleration", "filtered_max_abs", max),
                          ("displacement", "dmf", max)):
        env = doc["monitors"]["mid"][q]
        for i in range(n):
            values = {t: doc["per_train"][t]["monitors"]["mid"][q][stat][i] for t in TRAINS}
            assert env[stat][i] == pick(values.values())
            assert values[env["governing_train"][stat][i]] == env[stat][i]
    governing = set(doc["monitors"]["mid"]["acceleration"]["governing_train"]["filtered_max_abs"])
    assert len(governing) >= 2  # different trains govern at different speeds
    static = [doc["per_train"][t]["monitors"]["mid"]["displacement"]["static_max"] for t in TRAINS]
    assert doc["monitors"]["mid"]["displacement"]["static_max"] == max(static)
    assert results_csv(doc).count("\n") == n + 1


def test_each_train_document_is_the_single_train_document(envelope):
    d, doc = envelope
    single = span_case("modal", train="HSLM-A4")
    single["analysis"]["speeds"] = d["analysis"]["speeds"]
    single["checks"] = d["checks"]
    assert doc["per_train"]["HSLM-A4"] == run_sweep(parse_case(single))


def test_checks_name_the_governing_train(envelope):
    _, doc = envelope
    acc = doc["checks"]["items"][0]
    env = doc["monitors"]["mid"]["acceleration"]
    i = doc["speeds"].index(acc["speed"])
    assert acc["value"] == env["filtered_max_abs"][i] and acc["train"] == env["governing_train"]["filtered_max_abs"][i]
    assert acc["value"] == max(v for v, s in zip(env["filtered_max_abs"], doc["speeds"]) if s <= 1.2 * 80.0)
    assert doc["checks"]["items"][-1]["status"] == "not_applicable"  # moving forces: no car body


def test_all_ten_hslm_a_and_validation():
    d = span_case("modal")
    d["train"] = {"library": "HSLM-A"}
    case = parse_case(d)
    assert case.train is None and [t.library for t in case.trains] == list(HSLM_A)
    both = several()
    both["train"] = {"library": "HSLM-A2"}
    with pytest.raises(CaseError) as err:
        parse_case(both)
    assert err.value.errors[0]["path"] == "$.trains"
    bad = several(["HSLM-A1", "HSLM-A12"])
    with pytest.raises(CaseError) as err:
        parse_case(bad)
    assert [e["path"] for e in err.value.errors] == ["$.trains[1].library"]
    neither = span_case("modal")
    del neither["train"]
    with pytest.raises(CaseError) as err:
        parse_case(neither)
    assert err.value.errors[0]["path"] == "$.train"


def test_cli_sweep_prints_the_envelope_and_one_line_per_check(tmp_path, capsys):
    from ttbi.cli import main

    d = several()
    d["checks"] = {"design_speed": 80.0, "deck_acceleration_limit": 0.5}
    path = tmp_path / "case.json"
    path.write_text(json.dumps(d))
    assert main(["validate", str(path)]) == 0
    assert "envelope of 3 trains (HSLM-A1 (50 moving axle forces)" in capsys.readouterr().out
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.splitlines()
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    checks = [line for line in lines if line.startswith("check ")]
    assert len(checks) == len(doc["checks"]["items"]) == 7
    acc = doc["checks"]["items"][0]
    assert checks[0].startswith(f"check deck_acceleration: {acc['value']:.4g} m/s^2 at {acc['speed']:g} m/s (mid, "
                                f"{acc['train']}) vs limit 0.5: fail")
    env = [line for line in lines if line.startswith("envelope of 3 trains, ")]
    assert [line.split(",")[1].split(":")[0].strip() for line in env] == ["mid", "quarter"]
    assert "per_train" in doc and (tmp_path / "out" / "results.csv").exists()


def test_uniform_and_library_trains_together():
    from conftest import case_dict

    d = case_dict("lou2007-verification")
    d["analysis"]["time_steps"] = 200
    d["analysis"]["speeds"] = {"start": 60.0, "stop": 70.0, "step": 10.0}
    d["trains"] = [d.pop("train"), {"library": "HSLM-A1"}]
    doc = run_sweep(parse_case(d))
    assert list(doc["per_train"]) == ["train0", "HSLM-A1"]
    env = doc["monitors"]["bridge_mid"]["displacement"]
    assert env["governing_train"]["max"] == ["HSLM-A1", "HSLM-A1"]  # 50 axles of 170 kN against 5 cars


def test_warnings_are_said_once_with_the_trains_they_concern():
    from solver.post.envelope import _grouped_warnings

    docs = [("A", {"warnings": ["w1", "w2"]}), ("B", {"warnings": ["w1"]}), ("C", {"warnings": ["w1", "w2"]})]
    assert _grouped_warnings(docs) == ["all trains: w1", "A, C: w2"]


def test_worked_example_case_and_its_figure(envelope):
    """docs/hslm-checks.md: the example case is valid (ten trains, checks); the figure script draws a document."""
    import sys

    from conftest import ROOT

    from solver import load_case

    case = load_case(str(ROOT / "examples" / "checks" / "lou2007-ex1-hslm-a.json"))
    assert len(case.trains) == 10 and case.checks.design_speed == 100.0 and case.analysis.speeds.count == 41
    sys.path.insert(0, str(ROOT / "examples" / "checks"))
    try:
        from envelope_figure import envelope_figure
    finally:
        sys.path.pop(0)
    _, doc = envelope
    fig = envelope_figure(doc)
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == len(TRAINS) + 3  # trains, envelope, limit, 1.2 v_d


def test_the_resonance_speeds_of_each_train_are_its_coach_length_times_f1_over_n(envelope):
    """HSLM-A repeats its axle forces every coach length D (EN 1991-2 Annex E): v_n = D·f1/n, per train."""
    _, doc = envelope
    f1 = doc["bridge_modes"][0]["frequency_hz"][0]
    assert [r["train"] for r in doc["resonance"]] == TRAINS
    for r in doc["resonance"]:
        coach = HSLM_A[r["train"]][1]
        assert r["d"] == pytest.approx(coach, abs=1e-6)
        assert r["bridges"][0]["speeds"] == pytest.approx([coach * f1 / n for n in range(1, 11)], rel=1e-9)
        assert r == dict(doc["per_train"][r["train"]]["resonance"][0], train=r["train"])
