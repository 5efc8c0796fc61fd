"""The results document (solver/post/results.schema.json) from run_sweep, and its CSV form."""

import csv
import io
import json
import math

import jsonschema
import pytest
from conftest import case_dict

from solver import build_model, case_summary, parse_case, results_csv, run_sweep
from solver.post.results import results_schema

SCHEMA = results_schema()
SPEEDS = [96.0, 40.0, 62.0]  # deliberately unsorted: the document sorts them


def short_case(name: str, monitors="keep") -> dict:
    d = case_dict(name)
    d["analysis"]["time_steps"] = 300
    if monitors != "keep":
        d["monitors"] = monitors
    return d


CASES = {
    # no track, one monitor
    "verification": short_case("lou2007-verification"),
    # track, bridge + rail + vehicle monitors, and a rail monitor at a pinned rail end (static deflection 0: dmf null)
    "ex1-full": short_case("lou2007-ex1-full", case_dict("lou2007-ex1-full")["monitors"]
                           + [{"name": "rail_end", "on": "rail", "x": 0.0}]),
    # default monitors (every span of every bridge, rail above, first and last car body)
    "ex2-defaults": short_case("lou2007-ex2-simple-spans", None),
    # moving forces: no vehicle monitors, no vehicle contact dynamics
    "ex1-moving-force": dict(short_case("lou2007-ex1-full", [{"name": "bridge_mid", "on": "bridge", "x": 69.0}]),
                             vehicle=dict(case_dict("lou2007-ex1-full")["vehicle"], model="moving_force")),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def sweep(request):
    case = parse_case(CASES[request.param])
    progress = []
    doc = run_sweep(case, speeds=SPEEDS, on_progress=lambda done, total: progress.append((done, total)))
    return case, doc, progress


def per_speed_lists(doc: dict):
    """(where, list) of every per-speed list of the document."""
    for name, monitor in doc["monitors"].items():
        for quantity in ("displacement", "acceleration", "moment"):
            for key, value in monitor.get(quantity, {}).items():
                if isinstance(value, list):
                    yield f"monitors.{name}.{quantity}.{key}", value
    for key, value in doc["contact"].items():
        if isinstance(value, list):
            yield f"contact.{key}", value
    for key in ("time_steps", "dt"):
        yield f"solver.{key}", doc["solver"][key]


def test_document_matches_the_schema(sweep):
    case, doc, _ = sweep
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    jsonschema.validate(doc, SCHEMA, cls=jsonschema.Draft202012Validator)
    assert doc["schema"] == "ttbi.results/1" and doc["case_name"] == case.name


def test_speeds_sorted_and_progress_reported(sweep):
    _, doc, progress = sweep
    assert doc["speeds"] == sorted(SPEEDS)
    assert progress == [(i, len(SPEEDS)) for i in range(len(SPEEDS) + 1)]


def test_every_per_speed_list_is_aligned_with_speeds(sweep):
    _, doc, _ = sweep
    lists = dict(per_speed_lists(doc))
    assert len(lists) > 3
    for where, values in lists.items():
        assert len(values) == len(doc["speeds"]), where


def test_monitors_and_modes_are_those_of_the_case(sweep):
    case, doc, _ = sweep
    model = build_model(case)
    assert list(doc["monitors"]) == [m.name for m in model.monitors]
    modes = case_summary(model)["bridge_modes"]
    assert [m["bridge"] for m in doc["bridge_modes"]] == [m["bridge"] for m in modes]
    for ours, theirs in zip(doc["bridge_modes"], modes):  # ARPACK's random start: equal to round-off only
        assert ours["omega"] == pytest.approx(theirs["omega"], rel=1e-10)
        assert ours["frequency_hz"] == pytest.approx(theirs["frequency_hz"], rel=1e-10)
    for point in model.monitors:
        entry = doc["monitors"][point.name]
        assert entry["on"] == point.on
        assert ("moment" in entry) == (point.on != "vehicle")
        if point.on == "vehicle":
            assert "static_max" not in entry["displacement"]  # no static reference for the car bodies
        else:
            assert entry["x"] == point.x


def test_resonance_speeds_are_d_f1_over_n_with_d_the_vehicle_length(sweep):
    """Every case here runs the paper's vehicles: d = L1 + L2 + Ld = 8.75 + 8.75 + 6 = 23.5 m (Table 1)."""
    _, doc, _ = sweep
    [r] = doc["resonance"]
    assert (r["d"], r["how"]) == (23.5, "d = L1 + L2 + Ld = 8.75 + 8.75 + 6 m")
    assert [b["bridge"] for b in r["bridges"]] == [m["bridge"] for m in doc["bridge_modes"]]
    for b, m in zip(r["bridges"], doc["bridge_modes"]):
        assert b["f1"] == m["frequency_hz"][0]
        assert b["speeds"] == pytest.approx([23.5 * b["f1"] / n for n in range(1, 11)], rel=1e-12)


def test_the_first_resonance_of_the_verification_bridge_is_d_times_its_beam_frequency():
    """32 m simply supported beam: f1 = (π / 2L²)·√(EI/m) = 4.077 Hz, so v1 = 23.5 m × f1 = 95.8 m/s."""
    d = CASES["verification"]
    b = d["bridges"][0]
    f1 = math.pi / (2 * 32.0**2) * math.sqrt(b["E"] * b["I"] / b["mass_per_length"])
    doc = run_sweep(parse_case(d), speeds=[90.0])
    assert doc["resonance"][0]["bridges"][0]["speeds"][0] == pytest.approx(23.5 * f1, rel=1e-4)


def test_dmf_is_max_over_static_max(sweep):
    _, doc, _ = sweep
    checked = 0
    for name, monitor in doc["monitors"].items():
        for quantity in ("displacement", "moment"):
            block = monitor.get(quantity, {})
            if "static_max" not in block:  # vehicles: no static reference
                continue
            scale = max(abs(block["static_max"]), abs(block["static_min"]))
            for key, extreme, static in (("dmf", "max", "static_max"), ("dmf_min", "min", "static_min")):
                if abs(block[static]) < 1e-12 * scale or scale == 0:
                    assert block[key] == [None] * len(doc["speeds"]), (name, quantity, key)
                    continue
                for i, dmf in enumerate(block[key]):
                    assert dmf == block[extreme][i] / block[static], (name, quantity, key, i)
                    checked += 1
    assert checked >= 2 * len(doc["speeds"])


@pytest.mark.parametrize("name, x", [("lou2007-ex1-full", 0.0), ("lou2007-ex1-full", 24.0),
                                     ("lou2007-verification", 0.0), ("lou2007-verification", 32.0)])
def test_zero_static_values_at_pinned_ends_give_null_dmf(name, x):
    """At a pinned end (rail end, bridge abutment) deflection and moment are zero, statically and
    dynamically (M = −EI w″ = 0 where the rotation is free): DMF null, not noise/noise."""
    d = short_case(name, [{"name": "end", "on": "bridge", "x": x}])
    if d["track"] and x == 0.0:
        d["monitors"][0]["on"] = "rail"
    doc = run_sweep(parse_case(d), speeds=[40.0, 96.0])
    for quantity in ("displacement", "moment"):
        block = doc["monitors"]["end"][quantity]
        assert block["static_max"] == block["static_min"] == 0.0
        assert block["max"] == block["min"] == [0.0, 0.0]
        assert block["dmf"] == block["dmf_min"] == [None, None]


def test_no_nan_anywhere(sweep):
    _, doc, _ = sweep
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc

    def numbers(x):
        if isinstance(x, dict):
            for v in x.values():
                yield from numbers(v)
        elif isinstance(x, list):
            for v in x:
                yield from numbers(v)
        elif isinstance(x, float):
            yield x

    assert all(math.isfinite(v) for v in numbers(doc))


def test_contact_forces(sweep):
    case, doc, _ = sweep
    model = build_model(case)
    lo, hi = doc["contact"]["min_force"], doc["contact"]["max_force"]
    if model.n_vehicle == 0:  # moving forces carry exactly their static loads
        assert lo == [model.vehicles.load.min()] * len(lo) and hi == [model.vehicles.load.max()] * len(hi)
    for a, b in zip(lo, hi):
        assert 0 < a <= model.vehicles.load.min() and b >= model.vehicles.load.max()


def test_csv_has_one_row_per_speed(sweep):
    _, doc, _ = sweep
    rows = list(csv.reader(io.StringIO(results_csv(doc))))
    header, body = rows[0], rows[1:]
    assert len(body) == len(doc["speeds"])
    assert header[0] == "speed [m/s]" and len(set(header)) == len(header)
    assert all(len(row) == len(header) for row in body)
    assert [float(row[0]) for row in body] == doc["speeds"]
    column = {h: i for i, h in enumerate(header)}
    for where, values in per_speed_lists(doc):
        if where.startswith("solver."):
            continue
        monitor_key = where.removeprefix("monitors.")
        name = next(h for h in header if h.startswith(monitor_key + " ["))
        for row, value in zip(body, values):
            cell = row[column[name]]
            assert (cell == "") if value is None else (float(cell) == value), (where, cell, value)


def test_sweep_over_the_case_speed_range_in_two_workers():
    """Without ``speeds`` the case's own range (inclusive of stop); two workers give the same document."""
    d = short_case("lou2007-verification")
    d["analysis"]["speeds"] = {"start": 40.0, "stop": 44.0, "step": 2.0}
    case = parse_case(d)
    serial = run_sweep(case)
    assert serial["speeds"] == [40.0, 42.0, 44.0]
    assert run_sweep(case, workers=2) == serial
