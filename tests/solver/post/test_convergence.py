"""Convergence (solver.case.refine, solver.post.convergence): the refined cases, the governing speeds, and the
convergence block of a case that is converged and of one that is not; ttbi sweep --check-convergence."""

import io
import json

import jsonschema
import openpyxl
import pytest
from conftest import case_dict

from solver import parse_case, run_sweep
from solver.case.refine import refined_case
from solver.case.size import rail_element_length, time_grid
from solver.post.convergence import TOLERANCE, convergence_cases, governing_runs
from solver.post.results import results_schema
from solver.post.workbook import results_xlsx
from ttbi.cli import main


def test_refined_case_halves_the_time_step_and_the_elements():
    d = case_dict("lou2007-ex1-full")
    d["analysis"]["free_vibration_time"] = 0.1
    case = parse_case(d)
    fine, finer_mesh = refined_case(case, time=2, space=1), refined_case(case, time=1, space=2)
    for v in (60.0, 150.0):
        coarse, half = time_grid(case, v), time_grid(fine, v)
        assert half.n_passage == 2 * coarse.n_passage and half.dt == pytest.approx(coarse.dt / 2, rel=1e-12)
        assert (half.n_total - half.n_passage) * half.dt == pytest.approx(0.1, abs=half.dt)  # the tail keeps 0.1 s
        assert time_grid(finer_mesh, v) == coarse
    assert finer_mesh.mesh.element_length == 0.75 and fine.mesh.element_length == 1.5
    d["analysis"]["dt_max"] = 1e-4  # Δt_max governs: still exactly twice the steps
    case = parse_case(d)
    coarse, half = time_grid(case, 60.0), time_grid(refined_case(case, 2, 1), 60.0)
    assert half.n_passage == 2 * coarse.n_passage > 2 * d["analysis"]["time_steps"]


def test_the_default_model_is_refined_past_its_own_rules():
    """Hertz contact: the contact model's time-step rule and the rail-mesh rule govern the default model, so
    Δt/2 and l/2 must refine past them (the refined case states the finer rail mesh)."""
    d = case_dict("lou2007-ex1-full")
    del d["preset"]
    case = parse_case(d)
    assert case.hertz and time_grid(case, 104.0).n_passage > d["analysis"]["time_steps"]  # the rule governs
    fine, finer_mesh = refined_case(case, time=2, space=1), refined_case(case, time=1, space=2)
    assert time_grid(fine, 104.0).n_passage == 2 * time_grid(case, 104.0).n_passage
    assert finer_mesh.mesh.rail_element_length == pytest.approx(rail_element_length(case) / 2, rel=1e-12)
    assert finer_mesh.mesh.element_length == 0.75


def test_default_monitors_stay_at_their_points_in_the_refined_mesh():
    """Span 30 m, l = 2 m: the default midspan monitor is the node nearest 15 m, x = 16 m; with l = 1 m the
    default would move to 15 m, so the refined case keeps the case's monitors."""
    d = case_dict("lou2007-ex1-full")
    d.pop("monitors", None)
    d["mesh"]["element_length"] = 2.0
    d["track"]["left_approach"] = d["track"]["right_approach"] = 24.0
    cases = convergence_cases(parse_case(d))
    xs = {m.name: m.x for m in cases["l_half"][0].monitors if m.on == "bridge"}
    assert cases["l_half"][0].mesh.element_length == 1.0
    assert xs["bridge_b0_s0"] == 24.0 + 16.0


def test_a_converged_case_has_small_changes_and_no_warning():
    """The verification case (5 full vehicles on a 32 m span, l = 3.2 m, 2000 steps) at 90 and 96 m/s: every
    peak governs at 96 m/s (resonance) and changes by < 0.4 % (measured: displacement 4e-5, moment 9e-5,
    filtered acceleration 3.6e-3, contact 1.4e-4 of P)."""
    d = case_dict("lou2007-verification")
    d["analysis"]["speeds"] = {"start": 90.0, "stop": 96.0, "step": 6.0}
    d["analysis"]["convergence_check"] = True
    doc = run_sweep(parse_case(d))
    jsonschema.validate(doc, results_schema())
    block = doc["convergence"]
    assert [run["speed"] for run in block["runs"]] == [96.0]
    assert block["runs"][0]["dt_half"] == pytest.approx(block["runs"][0]["dt"] / 2, rel=1e-12)
    assert block["passed"] and not any(w.startswith("not converged") for w in doc["warnings"])
    by = {(it["monitor"], it["quantity"], it["stat"]): it for it in block["items"]}
    assert set(by) == {("bridge_mid", "displacement", "max"), ("bridge_mid", "moment", "max"),
                       ("bridge_mid", "acceleration", "filtered_max_abs"), (None, "contact_force", "min"),
                       (None, "contact_force", "max")}
    displacement = by[("bridge_mid", "displacement", "max")]
    assert displacement["value"] == doc["monitors"]["bridge_mid"]["displacement"]["max"][1]
    assert displacement["change_dt_half"] < 2e-4 and displacement["change_l_half"] < 2e-4
    assert displacement["tolerance"] == TOLERANCE["bridge"] == 0.005
    assert max(max(it["change_dt_half"], it["change_l_half"]) for it in block["items"]) < 0.004
    book = openpyxl.load_workbook(io.BytesIO(results_xlsx(doc)))  # the workbook lists the changes
    rows = [[c.value for c in row] for row in book["summary"].iter_rows()]
    head = next(i for i, row in enumerate(rows) if row[0] == "convergence")
    got = rows[head + 1:head + 1 + len(block["items"])]
    assert [(r[1], r[2], r[3], r[9]) for r in got] == [(it["monitor"], it["quantity"], it["stat"], False)
                                                       for it in block["items"]]
    assert [(r[4], r[6], r[7]) for r in got] == [pytest.approx((it["speed"], it["change_dt_half"], it["change_l_half"]),
                                                               rel=1e-12) for it in block["items"]]
    header = [c.value for c in book["results"][1]]
    assert "running_safety.unloading_ratio [-]" in header


def test_example_1_rail_and_contact_are_not_converged_at_the_papers_mesh(tmp_path, capsys):
    """Example 1 as shipped (l = 1.5 m) at 104 m/s, by ``ttbi sweep --check-convergence``: halving the
    elements moves the rail peak by 3.3 % (tolerance 1 %) and the smallest contact force by 12 % of P
    (tolerance 3 %): the block flags them and warns."""
    path = tmp_path / "ex1.json"
    d = case_dict("lou2007-ex1-full")
    d["monitors"] = [m for m in d["monitors"] if m["on"] != "vehicle"]
    path.write_text(json.dumps(d))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--speeds", "104:104:1",
                 "--check-convergence"]) == 0
    out = capsys.readouterr()
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert doc["case"]["analysis"]["convergence_check"] is True
    by = {(it["monitor"], it["stat"]): it for it in doc["convergence"]["items"]}
    rail = by[("rail_mid", "max")]
    assert rail["exceeded"] and rail["change_l_half"] == pytest.approx(0.0325, abs=0.003)
    contact = by[(None, "min")]
    assert contact["exceeded"] and contact["change_l_half"] == pytest.approx(0.121, abs=0.01)
    assert not doc["convergence"]["passed"]
    assert any(w.startswith("not converged: rail_mid displacement max at 104 m/s") for w in doc["warnings"])
    assert "beyond their tolerance" in out.out and "not converged: contact" in out.err
    ratio = doc["running_safety"]["unloading_ratio"][0]
    assert f"running safety: largest wheel unloading ΔP/P = {ratio:.3g} at 104 m/s" in out.out
    assert "0 contact losses over the bridges" in out.out


def test_governing_runs_are_the_speeds_of_the_peaks_deduplicated():
    """The verification case's one monitor (bridge_mid): its displacement governs at j = 1, its filtered
    acceleration at j = 1 too, the smallest contact force at j = 2, the largest (equal everywhere) at the first."""
    rows = [(1.0, 5.0, 0.5), (3.0, 6.0, 0.7), (2.0, 2.0, 0.1)]
    results = {(0, j): {"monitors": {"bridge_mid": {"displacement": {"max": d},
                                                    "acceleration": {"filtered_max_abs": a}}},
                        "contact": {"min": c, "max": 1.0}, "running_safety": {}} for j, (d, a, c) in enumerate(rows)}
    case = parse_case(case_dict("lou2007-verification"))
    assert governing_runs(case, results) == [(0, 0), (0, 1), (0, 2)]
    results = {run: dict(r, running_safety=None) for run, r in results.items()}  # moving forces: no contact peaks
    assert governing_runs(case, results) == [(0, 1)]


def test_an_envelope_checks_each_peak_in_the_train_that_governs_it():
    """Full vehicles and moving forces on the verification span: each peak is solved again in the train (and at
    the speed) where the envelope's value comes from, and names it; the contact peaks come from the full
    vehicles (moving forces carry their load exactly)."""
    d = case_dict("lou2007-verification")
    d.pop("train"), d.pop("vehicle")
    d["trains"] = [{"library": "lou2007-table1", "model": model} for model in ("full", "moving_force")]
    d["analysis"]["time_steps"] = 300
    doc = run_sweep(parse_case(d), speeds=[90.0, 96.0], check_convergence=True)
    jsonschema.validate(doc, results_schema())
    block = doc["convergence"]
    for it in block["items"]:
        per_train = doc["per_train"][it["train"]]
        j = per_train["speeds"].index(it["speed"])
        if it["group"] == "contact":
            assert it["train"] == "lou2007-table1"
            assert it["value"] == per_train["contact"][f"{it['stat']}_force"][j]
        else:
            assert it["value"] == per_train["monitors"][it["monitor"]][it["quantity"]][it["stat"]][j]
    assert {run["train"] for run in block["runs"]} <= {"lou2007-table1", "lou2007-table1#1"}
    assert all(it["change_dt_half"] is not None and it["change_l_half"] is not None for it in block["items"])
