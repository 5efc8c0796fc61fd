"""The Woodbury path equals the direct path (issue 2): every peak of the two agrees to 1e-8 of the
largest magnitude of that quantity over the speeds tested — on every shared case and on variants that
cover the vehicle models, track or none, single/multi-span/series bridges, both integrators,
acceleration, free rail ends, rail damping, a free-vibration tail and a rail irregularity.

The direct path costs ~1–3 ms a step, so the cases run with 400 time steps."""

import copy
import math

import pytest
from conftest import CASES, case_dict

from solver import build_model, parse_case, solve_speed
from solver.model.irregularity import sinusoid, smooth
from solver.solve import woodbury
from solver.solve.woodbury import solved_rows
from solver.sweep import time_grid

SPEEDS = (50.0, 100.0)
TIME_STEPS = 400
AGREE = 1e-8


def short(name: str, **changes) -> dict:
    """Shipped case ``name`` with 400 time steps (no ``dt_max``), on the finite elements (a case of the modal
    path is compared on the two finite-element paths), and ``changes`` applied: ``vehicle_model``, ``track``
    (None removes it, shifting the bridge monitors), ``rail`` (dict merged into track.rail), ``track_fields``,
    ``analysis`` (dict merged)."""
    d = copy.deepcopy(case_dict(name))
    d["analysis"]["time_steps"] = TIME_STEPS
    d["analysis"].pop("dt_max", None)
    d["analysis"]["solution"] = "finite_element"
    if "vehicle_model" in changes:
        d["vehicle"]["model"] = changes["vehicle_model"]
    if "track" in changes and changes["track"] is None and d["track"]:
        start = d["track"]["left_approach"]
        d["track"] = None
        d["monitors"] = [dict(m, x=m["x"] - start) if m["on"] == "bridge" else m
                         for m in d["monitors"] if m["on"] != "rail"]
    if d["track"]:
        d["track"]["rail"].update(changes.get("rail", {}))
        d["track"].update(changes.get("track_fields", {}))
    d["analysis"].update(changes.get("analysis", {}))
    if d.get("vehicle") and d["vehicle"]["model"] == "moving_force":
        d["monitors"] = [m for m in d["monitors"] if m["on"] != "vehicle"]
    return d


def hertz(name: str, n_vehicles: int = 1, span: float | None = None, **changes) -> dict:
    """:func:`short` of ``name`` without the paper preset (so with Hertz contact, the rail continued and the
    rail mesh of the rules), cut to ``n_vehicles`` and a deck of one ``span`` where given, with 200 steps
    (``force_time_steps``) and the speeds tested (which size the pre-roll) so the direct path stays cheap."""
    d = short(name, **changes)
    d.pop("preset", None)
    d["analysis"].update(force_time_steps=True, time_steps=200,
                         speeds={"start": SPEEDS[0], "stop": SPEEDS[1], "step": SPEEDS[1] - SPEEDS[0]})
    if "train" in d:
        d["train"]["n_vehicles"] = n_vehicles
    if span is not None:
        d["bridges"] = [dict(d["bridges"][0], spans=[span])]
        start = d["track"]["left_approach"] if d["track"] else 0.0
        d["monitors"] = [m for m in d["monitors"] if m["on"] == "vehicle"] + [
            {"name": "deck", "on": "bridge", "x": start + span / 2}] + (
            [{"name": "rail", "on": "rail", "x": start + span / 2}] if d["track"] else [])
    if d["track"]:
        d["track"]["left_approach"] = d["track"]["right_approach"] = 3.0
        d["monitors"] = [dict(m, x=m["x"] - 21.0) if m["on"] != "vehicle" else m for m in d["monitors"]]
    return d


def _dip(length: float) -> dict:
    """A profile irregularity: a cosine dip 3 mm deep and 2 m long from x = 4 m (the wheels leave the rail)."""
    x = [i * 0.05 for i in range(int(length / 0.05) + 1)]
    r = [1.5e-3 * (1 - math.cos(math.pi * (xi - 4.0))) if 4.0 <= xi <= 6.0 else 0.0 for xi in x]
    return {"kind": "profile", "x": x, "r": r}


SHARED = sorted(p.stem for p in CASES.glob("*.json"))

VARIANTS = {  # id: (case, irregularity)
    "moving-force-track-series": (short("lou2007-ex2-simple-spans", vehicle_model="moving_force"), smooth),
    "moving-force-no-track-single": (short("lou2007-verification", vehicle_model="moving_force"), smooth),
    "moving-force-no-track-multi": (short("lou2007-ex1-full", vehicle_model="moving_force", track=None), smooth),
    "half-no-track-single": (short("lou2007-verification", vehicle_model="half"), smooth),
    "full-no-track-series": (short("lou2007-ex2-simple-spans", track=None), smooth),
    "half-no-track-series": (short("lou2007-ex2-simple-spans", vehicle_model="half", track=None), smooth),
    "newmark-average": (short("lou2007-ex1-full", analysis={"integrator": {"method": "newmark"}}), smooth),
    "newmark-damped-no-track": (short("lou2007-verification", analysis={
        "integrator": {"method": "newmark", "beta": 0.3025, "gamma": 0.6}}), smooth),
    "accelerating-half": (short("lou2007-ex1-half", analysis={"acceleration": 2.0}), smooth),
    "braking-no-track": (short("lou2007-verification", analysis={
        "acceleration": -3.0, "speeds": {"start": SPEEDS[0], "stop": SPEEDS[1], "step": 10.0}}), smooth),
    "free-rail-ends-rail-damping": (short("lou2007-ex2-simple-spans", rail={"damping_ratio": 0.05},
                                          track_fields={"rail_ends": "free"}), smooth),
    "free-vibration-tail": (short("lou2007-ex1-full", analysis={"free_vibration_time": 0.5}), smooth),
    "free-vibration-tail-no-track": (short("lou2007-verification", analysis={"free_vibration_time": 1.0}), smooth),
    "irregularity-track": (short("lou2007-ex1-full"), sinusoid(1e-3, 12.0)),
    "irregularity-half-series": (short("lou2007-ex2-simple-spans", vehicle_model="half"), sinusoid(5e-4, 7.3)),
    "irregularity-no-track": (short("lou2007-verification"), sinusoid(1e-3, 20.0)),
    "irregularity-moving-force": (short("lou2007-ex1-full", vehicle_model="moving_force"), sinusoid(1e-3, 12.0)),
    "hertz-full-track-newmark": (hertz("lou2007-ex1-full", n_vehicles=2, span=12.0, analysis={
        "integrator": {"method": "newmark"}}), smooth),
    "hertz-half-track-irregularity": (hertz("lou2007-ex1-half", span=12.0), sinusoid(5e-4, 3.7)),
    "hertz-no-track-accelerating": (hertz("lou2007-verification", n_vehicles=2, analysis={"acceleration": 2.0}),
                                    smooth),
    "hertz-moving-force-track": (hertz("lou2007-ex1-full", span=12.0, vehicle_model="moving_force"), smooth),
}
VARIANTS["rigid-continued-rail"] = (dict(hertz("lou2007-ex1-half", span=12.0), contact={"model": "rigid"}),
                                   sinusoid(5e-4, 3.7))
VARIANTS["hertz-separation"] = (dict(hertz("lou2007-ex1-full", span=12.0), irregularity=_dip(18.0)), smooth)


def peaks(result: dict) -> dict:
    """{(monitor, quantity): {key: value}} of one speed's result, contact included."""
    out = {(name, q): dict(block) for name, monitor in result["monitors"].items() for q, block in monitor.items()}
    out[("contact", "force")] = dict(result["contact"])
    return out


def assert_paths_agree(case: dict, irregularity=smooth) -> None:
    model = build_model(parse_case(case))
    runs = {path: [solve_speed(model, v, path, irregularity) for v in SPEEDS] for path in ("woodbury", "direct")}
    fast, plain = ([peaks(r) for r in runs[p]] for p in ("woodbury", "direct"))
    assert fast[0].keys() == plain[0].keys()
    for quantity in fast[0]:
        values = [v for per_speed in plain for v in per_speed[quantity].values() if v is not None]
        scale = max(abs(v) for v in values)
        for a, b in zip(fast, plain):
            assert a[quantity].keys() == b[quantity].keys()
            for key in a[quantity]:
                if b[quantity][key] is None:
                    assert a[quantity][key] is None
                    continue
                assert abs(a[quantity][key] - b[quantity][key]) <= AGREE * scale, (quantity, key, a[quantity][key],
                                                                                  b[quantity][key], scale)
    for a, b in zip(runs["woodbury"], runs["direct"]):
        assert (a["dt"], a["time_steps"], a["warnings"]) == (b["dt"], b["time_steps"], b["warnings"])


@pytest.mark.parametrize("name", SHARED)
def test_paths_agree_on_shared_case(name):
    assert_paths_agree(short(name))


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_paths_agree_on_variant(variant):
    case, irregularity = VARIANTS[variant]
    assert_paths_agree(case, irregularity)


@pytest.mark.parametrize("path", ["woodbury", "direct"])
def test_zero_irregularity_is_exactly_smooth(path):
    model = build_model(parse_case(short("lou2007-ex1-half")))
    smooth_result = solve_speed(model, 80.0, path)
    assert solve_speed(model, 80.0, path, sinusoid(0.0, 10.0)) == smooth_result
    assert solve_speed(model, 80.0, path, sinusoid(1e-3, 10.0)) != smooth_result  # and a real one is not ignored


def test_the_hertz_variants_leave_the_quiet_continuation_out():
    """The Hertz kernel solves the rail's continuation only near the wheels (woodbury.solved_rows); the direct
    path solves every row, so the variants above check that what is left out changes no peak beyond 1e-8.  Here:
    that they do leave rows out, at the start (ahead of the train) and at the end (behind it), with the margins
    of the rule: 30/β ahead, β = β_r √(1 − (v/v_cr)²), and max(that, v · 30 · 2 m_r / c_rb) behind."""
    model = build_model(parse_case(VARIANTS["hertz-full-track-newmark"][0]))
    dt = time_grid(model, SPEEDS[1]).dt
    element_lo, element_hi, first, last, behind, ahead = solved_rows(model, SPEEDS[1], SPEEDS[1], dt)
    track = model.case.track
    beta = (track.bed.stiffness / (4 * track.rail.E * track.rail.I)) ** 0.25
    v_cr = (4 * track.bed.stiffness * track.rail.E * track.rail.I / track.rail.mass_per_length ** 2) ** 0.25
    waves = max(1.0, model.l_run / (4 * SPEEDS[1] * dt))  # the steps per rail element beyond the rule's 4
    expected_ahead = waves * 30 / (beta * math.sqrt(1 - (SPEEDS[1] / v_cr) ** 2))
    expected_behind = max(expected_ahead, waves * SPEEDS[1] * 30 * 2 * track.rail.mass_per_length / track.bed.damping)
    assert ahead == math.ceil(expected_ahead / model.l_run) and behind == math.ceil(expected_behind / model.l_run)
    n_el = element_lo.size
    start, end = ((model.running_offset + x_lead) / model.l_run for x_lead in (0.0, model.passage_length))
    assert start.max() + ahead < n_el - 1  # at the start the continuation far ahead of the train is left out
    assert end.min() - behind > 0  # and at the end the continuation far behind it
    assert 0 < first <= last < n_el - 1 and element_lo[first] < element_hi[last]  # the modelled track always in


def test_no_continuation_row_is_left_out_without_bed_damping():
    case = copy.deepcopy(VARIANTS["hertz-full-track-newmark"][0])
    case["track"]["bed"]["damping"] = 0.0
    model = build_model(parse_case(case))
    *_, behind, ahead = solved_rows(model, SPEEDS[1], SPEEDS[1], time_grid(model, SPEEDS[1]).dt)
    assert behind == ahead == model.running_dofs.shape[0]


@pytest.mark.parametrize("left, right, refine", [(24.0, 24.0, 1), (24.0, 24.0, 2), (0.0, 24.0, 1), (24.0, 0.0, 1)])
def test_leaving_the_quiet_continuation_out_changes_no_peak_of_example_1(monkeypatch, left, right, refine):
    """Example 1 with the default model at its own steps (4984 at 150 m/s, the train of five vehicles on 114 m
    of continuation at the start), at twice them (the distances doubled for the rail's waves), and with no
    approach on one side (the continuation beside a deck end kept within the distances of it: with the rows
    bounded by the modelled track's, the rail there was clamped under a moving deck, 1 % off at a rail monitor
    1.5 m from the track's start, and the last deck's end rotation, numbered after the track's last rail node,
    was never solved, the deck's acceleration 14 % off): every peak with the quiet continuation left out is
    within 1e-9 of the one solved on every row (measured: 1.4e-10 at most over 10–200 m/s, docs/theory.md)."""
    case = copy.deepcopy(case_dict("lou2007-ex1-full"))
    case.pop("preset")
    shift = left - case["track"]["left_approach"]
    case["track"].update(left_approach=left, right_approach=right)
    case["monitors"] = [dict(m, x=m["x"] + shift) for m in case["monitors"] if m["on"] != "vehicle"]
    case["monitors"] += [{"name": "rail_start", "on": "rail", "x": 1.5},
                         {"name": "car_last", "on": "vehicle", "vehicle": -1, "point": "cg"}]
    case["analysis"]["time_step_refinement"] = refine
    model = build_model(parse_case(case))
    fast = peaks(solve_speed(model, 150.0))
    every_row = solved_rows(model, 150.0, 150.0, time_grid(model, 150.0).dt)
    n_el = model.running_dofs.shape[0]
    assert every_row[4] < n_el and every_row[5] < n_el  # the rule leaves rows out here
    monkeypatch.setattr(woodbury, "solved_rows", lambda model, slowest, fastest, dt: (*every_row[:4], n_el, n_el))
    full = peaks(solve_speed(model, 150.0))
    assert fast.keys() == full.keys()
    for quantity in full:
        for key, value in full[quantity].items():
            if value is not None:
                assert abs(fast[quantity][key] - value) <= 1e-9 * abs(value), (quantity, key)


def test_the_rail_left_behind_is_clamped_at_rest(monkeypatch):
    """Fine steps on coarse rail elements (0.375 m, 30 steps per element at 150 m/s, one vehicle on a 12 m deck):
    the continuation the train has left is clamped at rest (woodbury._clamp_behind).  Solved from the cut on with
    the whole matrix's factor, those rows were condensed into the solved ones, and what they were given back each
    step made the run diverge (Newton failed in 119 of the 4000 steps).  With the distances of the static decay
    (the rule's factor for the waves left out, so that rows are cut at all) the run stays within 1e-4 of solving
    every row (measured 1.8e-5: the waves cut)."""
    case = copy.deepcopy(case_dict("lou2007-ex1-full"))
    case.pop("preset")
    case["train"]["n_vehicles"] = 1
    case["track"]["left_approach"] = case["track"]["right_approach"] = 6.0
    case["bridges"] = [dict(case["bridges"][0], spans=[12.0])]
    case["monitors"] = [{"name": "bridge_mid", "on": "bridge", "x": 12.0},
                        {"name": "rail_mid", "on": "rail", "x": 12.0}]
    case["mesh"]["rail_element_length"] = 0.375
    case["analysis"].update(time_steps=4000, force_time_steps=True)
    model = build_model(parse_case(case))
    speed = 150.0
    dt = time_grid(model, speed).dt
    assert model.l_run / (speed * dt) > 25  # steps per rail element
    rule = solved_rows(model, speed, speed, dt)
    n_el = model.running_dofs.shape[0]
    static = solved_rows(model, speed, speed, model.l_run / (4 * speed))  # the distances of the static decay alone
    assert static[4] < rule[4] and static[4] < n_el  # rows are cut behind the train
    runs = {}
    for name, rows in (("static", static), ("every row", (*rule[:4], n_el, n_el))):
        monkeypatch.setattr(woodbury, "solved_rows", lambda model, slowest, fastest, dt, rows=rows: rows)
        runs[name] = peaks(solve_speed(model, speed))
    for quantity, block in runs["every row"].items():
        for key, value in block.items():
            if value is not None:
                assert runs["static"][quantity][key] == pytest.approx(value, rel=1e-4, abs=1e-12), (quantity, key)
