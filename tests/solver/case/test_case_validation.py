"""Case validation (docs/case-reference.md): every bad case is a CaseError that names the JSON path of
the bad field with a sentence a person understands, never a traceback; the shipped cases are valid."""

import copy
import json

import pytest
from conftest import CASES, case_dict

from solver import CaseError, parse_case

BASE = "lou2007-ex1-full"  # track, 3-span bridge, bridge/rail/vehicle monitors


def edited(edit, name: str = BASE) -> dict:
    """A copy of a shipped case changed in place by ``edit(d)``."""
    d = copy.deepcopy(case_dict(name))
    edit(d)
    return d


def case_errors(data) -> list[dict]:
    """The errors parse_case reports for ``data`` (it must refuse it with a CaseError)."""
    with pytest.raises(CaseError) as info:
        parse_case(data)
    err = info.value
    # No chained pydantic/json exception behind it: what the user sees is the list, not a traceback.
    assert err.__cause__ is None and err.__suppress_context__
    assert err.errors, "a CaseError without errors"
    for e in err.errors:
        assert set(e) == {"loc", "path", "msg"}
        assert isinstance(e["msg"], str) and len(e["msg"]) > 10 and "Traceback" not in e["msg"]
        assert e["path"].startswith("$")
        assert e["path"] in str(err)
    return err.errors


def assert_error(data, path: str, *words: str) -> dict:
    """``data`` is refused with an error at ``path`` whose message contains every one of ``words``."""
    errors = case_errors(data)
    at = [e for e in errors if e["path"] == path]
    assert at, f"no error at {path}: {errors}"
    msg = at[0]["msg"].lower()
    for word in words:
        assert word.lower() in msg, (path, msg)
    return at[0]


@pytest.mark.parametrize("name", sorted(p.stem for p in CASES.glob("*.json")))
def test_shipped_cases_are_valid(name):
    case = parse_case(case_dict(name))
    assert case.name
    assert parse_case((CASES / f"{name}.json").read_bytes()) == case  # bytes and dict agree


def set_at(d: dict, path: tuple, value) -> None:
    for key in path[:-1]:
        d = d[key]
    d[path[-1]] = value


NEGATIVE_MASSES = [
    (("vehicle", "car_body", "mass"), "$.vehicle.car_body.mass"),
    (("vehicle", "bogie", "mass"), "$.vehicle.bogie.mass"),
    (("vehicle", "wheelset", "mass"), "$.vehicle.wheelset.mass"),
    (("bridges", 0, "mass_per_length"), "$.bridges[0].mass_per_length"),
    (("track", "rail", "mass_per_length"), "$.track.rail.mass_per_length"),
]


@pytest.mark.parametrize("where, path", NEGATIVE_MASSES)
def test_negative_mass(where, path):
    assert_error(edited(lambda d: set_at(d, where, -1780.0)), path, "greater than 0")


def test_zero_span():
    err = assert_error(edited(lambda d: d["bridges"][0]["spans"].__setitem__(1, 0.0)),
                       "$.bridges[0].spans[1]", "greater than 0")
    assert err["loc"] == ["bridges", 0, "spans", 1]


def test_no_spans_at_all():
    assert_error(edited(lambda d: d["bridges"][0].update(spans=[])), "$.bridges[0].spans", "at least 1")


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_python_numbers(value):
    assert_error(edited(lambda d: d["bridges"][0].update(E=value)), "$.bridges[0].E", "finite")
    assert_error(edited(lambda d: d["track"]["bed"].update(stiffness=value)), "$.track.bed.stiffness", "finite")


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_json_numbers(literal):
    """Python's json reads NaN, Infinity and an overflowing 1e999 as non-finite floats: all refused."""
    text = json.dumps(case_dict(BASE)).replace('"stop": 200.0', f'"stop": {literal}')
    assert literal in text
    assert_error(text, "$.analysis.speeds.stop", "finite")
    assert_error(text.encode(), "$.analysis.speeds.stop", "finite")


def test_element_length_that_divides_nothing():
    errors = case_errors(edited(lambda d: d["mesh"].update(element_length=1.4)))
    paths = {e["path"] for e in errors}
    expected = {"$.bridges[0].spans[0]", "$.bridges[0].spans[1]", "$.bridges[0].spans[2]",
                "$.track.left_approach", "$.track.right_approach"}
    assert expected <= paths
    span = next(e for e in errors if e["path"] == "$.bridges[0].spans[1]")
    assert "1.4 m does not divide" in span["msg"] and "30.0 m" in span["msg"]


def test_element_length_that_divides_in_floating_point_only_roughly():
    """32 % 3.2 is not 0 in floating point: the check is relative (1e-9), so 3.2 divides 32."""
    parse_case(case_dict("lou2007-verification"))
    assert_error(edited(lambda d: d["mesh"].update(element_length=3.2 * (1 + 1e-6)), "lou2007-verification"),
                 "$.bridges[0].spans[0]", "does not divide")


@pytest.mark.parametrize("index, field, value, path, words", [
    (0, "x", 150.0, "$.monitors[0].x", ("not on a bridge", "24.0 m to 114.0 m")),  # beyond the bridge
    (0, "x", 12.0, "$.monitors[0].x", ("not on a bridge",)),  # on the embankment
    (0, "x", 69.7, "$.monitors[0].x", ("not a mesh node",)),
    (0, "bridge", 3, "$.monitors[0].bridge", ("only 1 bridges",)),
    (1, "x", 150.0, "$.monitors[1].x", ("beyond the end of the track", "138.0 m")),
    (2, "vehicle", 5, "$.monitors[2].vehicle", ("5 vehicles",)),
    (2, "vehicle", -6, "$.monitors[2].vehicle", ("5 vehicles",)),
])
def test_monitor_off_the_model(index, field, value, path, words):
    assert_error(edited(lambda d: d["monitors"][index].update({field: value})), path, *words)


def test_rail_monitor_without_track():
    d = edited(lambda d: d.update(track=None, monitors=[{"name": "r", "on": "rail", "x": 16.0}]),
               "lou2007-verification")
    assert_error(d, "$.monitors[0].on", "no track")


def test_monitor_at_a_joint_must_name_its_bridge():
    d = edited(lambda d: d["monitors"].__setitem__(0, {"name": "joint", "on": "bridge", "x": 54.0}),
               "lou2007-ex2-simple-spans")
    assert_error(d, "$.monitors[0].bridge", "joint", "name the bridge")
    d["monitors"][0]["bridge"] = 0
    parse_case(d)


def test_duplicate_monitor_names():
    assert_error(edited(lambda d: d["monitors"][1].update(name="bridge_mid")), "$.monitors[1].name", "used twice")


@pytest.mark.parametrize("n", [0, -1])
def test_empty_train(n):
    assert_error(edited(lambda d: d["train"].update(n_vehicles=n)), "$.train.n_vehicles", "greater than or equal to 1")


@pytest.mark.parametrize("where, path", [
    ((), "$.colour"),
    (("bridges", 0), "$.bridges[0].colour"),
    (("vehicle",), "$.vehicle.colour"),  # through the vehicle-model union
    (("analysis", "integrator"), "$.analysis.integrator.colour"),  # through the integrator union
    (("monitors", 2), "$.monitors[2].colour"),  # through the monitor union
])
def test_unknown_field(where, path):
    def add(d):
        for key in where:
            d = d[key]
        d["colour"] = "red"

    assert_error(edited(add), path, "unknown field")


@pytest.mark.parametrize("text", ['{"name": "x", ', '{"name": "x"} trailing', "", "{'name': 'single quotes'}"])
def test_malformed_json(text):
    errors = case_errors(text)
    assert errors[0]["path"] == "$" and errors[0]["msg"].startswith("malformed JSON")
    assert "line 1 column" in errors[0]["msg"]


def test_not_utf8():
    """A Latin-1 file ("Brücke") is not JSON text (RFC 8259 requires UTF-8): a CaseError, not a UnicodeDecodeError."""
    data = json.dumps(case_dict(BASE), ensure_ascii=False).replace("Example 1", "Brücke 1").encode("latin-1")
    errors = case_errors(data)
    assert errors[0]["path"] == "$" and errors[0]["msg"].startswith("malformed JSON")


@pytest.mark.parametrize("where, value, path, words", [
    (("train", "Ld"), "6.0", "$.train.Ld", ("valid number",)),  # a numeric string is still a string
    (("vehicle", "primary", "stiffness"), "stiff", "$.vehicle.primary.stiffness", ("valid number",)),
    (("train", "n_vehicles"), 5.5, "$.train.n_vehicles", ("valid integer",)),
    (("train", "n_vehicles"), True, "$.train.n_vehicles", ("valid integer",)),
    (("bridges", 0, "spans"), 30.0, "$.bridges[0].spans", ("valid list",)),
    (("name",), 7, "$.name", ("valid string",)),
    (("vehicle", "model"), "bicycle", "$.vehicle", ("full", "half", "moving_force")),
    (("track", "rail_ends"), "welded", "$.track.rail_ends", ("pinned", "free")),
])
def test_wrong_type(where, value, path, words):
    assert_error(edited(lambda d: set_at(d, where, value)), path, *words)


def test_integers_are_numbers():
    """JSON written with integers for real numbers ("spans": [30, 30, 30]) is valid."""
    d = edited(lambda d: d["bridges"][0].update(spans=[30, 30, 30], E=29430000000, mass_per_length=12000))
    assert parse_case(d).bridges[0].spans == [30.0, 30.0, 30.0]


def test_missing_field_and_not_an_object():
    assert_error(edited(lambda d: d.pop("mesh")), "$.mesh", "required")
    assert_error([1, 2], "$", "dictionary")
    assert_error("null", "$", "dictionary")


def test_several_errors_reported_together():
    def break_three(d):
        d["vehicle"]["wheelset"]["mass"] = -1.0
        d["bridges"][0]["spans"][1] = 0.0
        d["train"]["n_vehicles"] = 0

    paths = {e["path"] for e in case_errors(edited(break_three))}
    assert {"$.vehicle.wheelset.mass", "$.bridges[0].spans[1]", "$.train.n_vehicles"} <= paths
