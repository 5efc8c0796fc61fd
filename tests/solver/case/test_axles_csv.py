"""A train of axles from CSV (solver.case.axles_csv): with or without a header, any separator, errors naming the
line; the AVE of examples/ read back from its CSV is the example's train."""

import json
from pathlib import Path

import pytest

from solver import parse_case
from solver.case import CaseError
from solver.case.axles_csv import axle_train_from_csv

ROOT = Path(__file__).resolve().parents[3]


def messages(text: str) -> list[str]:
    with pytest.raises(CaseError) as caught:
        axle_train_from_csv(text)
    assert {e["path"] for e in caught.value.errors} == {"$.csv"}
    return [e["msg"] for e in caught.value.errors]


def test_the_ave_example_read_back_from_csv_is_its_train():
    case = json.loads((ROOT / "examples/cases/ave-20m-simple-span.json").read_text())
    rows = "\n".join(f"{a['x']},{a['load']}" for a in case["train"]["axles"])
    train = axle_train_from_csv("x [m],load [N]\n" + rows, name="AVE")
    assert train == case["train"] and len(train["axles"]) == 52
    assert parse_case(case).single_train.axles[51].x == case["train"]["axles"][51]["x"]


@pytest.mark.parametrize("text", [
    "0,172100\n3,172100\n14.5,160000\n",                         # no header
    "load [N]; x [m]\n172100; 0\n172100; 3\n160000; 14.5\n",      # header, columns swapped, semicolons
    "# AVE, first bogie\n\nx\tload\n0\t172100\n3\t172100\n\n14.5\t1.6e5\n",  # comment, blank lines, tabs
])
def test_header_optional_columns_by_name_and_any_separator(text):
    assert axle_train_from_csv(text) == {"axles": [{"x": 0.0, "load": 172100.0}, {"x": 3.0, "load": 172100.0},
                                                   {"x": 14.5, "load": 160000.0}]}


def test_errors_name_the_line():
    assert messages("x,load\n0,172100\n3,abc\n6;1;2\n\n9,inf\n") == [
        "line 3: load 'abc' is not a number", "line 4: 3 fields, expected 2: x [m] and load [N]",
        "line 6: load 'inf' is not a number"]
    # the train's rules, at the line of the axle: x = 0 first, then increasing, loads positive
    (first,) = messages("x,load\n2,172100\n5,172100\n")
    assert first.startswith("line 2: x: ") and "first axle is at x = 0" in first
    assert messages("0,172100\n3,172100\n\n3,150000\n") == [
        "line 4: x: x must increase from axle to axle (towards the rear of the train): axle 2 at 3.0 m is not behind "
        "axle 1 at 3.0 m"]
    assert messages("0,172100\n3,172100\n\n7,-5\n") == ["line 4: load: Input should be greater than 0"]
    assert messages("position, weight\n0, 1\n") == [
        "line 1: a header names the two columns x [m] and load [N], not 'position', 'weight'"]
    assert messages("0," + "9" * 50 + "z\n") == [f"line 1: load '{'9' * 40}…' is not a number"]
    assert messages("\n# nothing\n") == ["no axles: the file has no line with x [m] and load [N]"]
    assert messages("x, load\n") == ["no axles: the file has a header and no axle after it"]
