"""results.xlsx (solver.post.workbook) read back with openpyxl: a summary, the results (of an envelope: with
the governing trains) and a sheet per train, units in the headers, values those of the JSON results."""

import io

import pytest
from conftest import case_dict
from openpyxl import load_workbook

from solver import parse_case, run_sweep
from solver.case.base import KMH_PER_MS as KMH
from solver.post.results import csv_columns
from solver.post.workbook import results_xlsx, sheet_name

SPEEDS = [80.0, 90.0, 93.0, 99.0]


@pytest.fixture(scope="module")
def envelope():
    d = case_dict("ave-20m-simple-span")
    d["trains"] = [{"library": "HSLM-A1"}, d.pop("train")]
    return run_sweep(parse_case(d), speeds=SPEEDS)


def sheet(book, name) -> tuple[tuple, list[tuple]]:
    rows = list(book[name].iter_rows(values_only=True))
    return rows[0], rows[1:]


def test_a_sheet_per_train_with_the_json_values(envelope):
    book = load_workbook(io.BytesIO(results_xlsx(envelope)))
    assert book.sheetnames == ["summary", "results", "HSLM-A1", "AVE"]
    for name, document in (("results", envelope), ("HSLM-A1", envelope["per_train"]["HSLM-A1"]),
                           ("AVE", envelope["per_train"]["AVE"])):
        header, rows = sheet(book, name)
        assert len(rows) == len(SPEEDS)
        assert [r[0] for r in rows] == SPEEDS and [r[1] for r in rows] == pytest.approx([v * KMH for v in SPEEDS])
        for title, values in csv_columns(document):  # every CSV column, same header (units), same numbers
            column = [r[header.index(title)] for r in rows]  # (xlsx keeps 16 significant digits)
            assert [c is None for c in column] == [v is None for v in values], title
            assert [c for c in column if c is not None] == pytest.approx([v for v in values if v is not None],
                                                                        rel=1e-15, abs=0), title
    header, rows = sheet(book, "results")
    for stat in ("max", "dmf"):
        governing = [r[header.index(f"midspan.displacement.{stat} governing train")] for r in rows]
        assert governing == envelope["monitors"]["midspan"]["displacement"]["governing_train"][stat]
    assert "midspan.acceleration.filtered_max_abs [m/s^2]" in header and "midspan.moment.max [N m]" in header


def test_the_summary_has_the_checks_in_m_s_and_km_h(envelope):
    book = load_workbook(io.BytesIO(results_xlsx(envelope)))
    rows = [r for r in book["summary"].iter_rows(values_only=True)]
    facts = {r[0]: r[1] for r in rows if r and r[0] in ("case", "case SHA-256", "software")}
    assert facts["case"] == envelope["case_name"] and facts["case SHA-256"] == envelope["case_sha256"]
    head = next(i for i, r in enumerate(rows) if r[0] == "check")
    assert rows[head][:7] == ("check", "clause", "unit", "limit", "value", "speed [m/s]", "speed [km/h]")
    items = envelope["checks"]["items"]
    for row, item in zip(rows[head + 1:head + 1 + len(items)], items):
        assert (row[0], row[5], row[9]) == (item["id"], item["speed"], item["status"])
        assert row[4] == (None if item["value"] is None else pytest.approx(item["value"], rel=1e-15))
        if item["speed"] is not None:
            assert row[6] == pytest.approx(item["speed"] * KMH)
    assert rows[head + 1][8] == items[0]["train"]
    f1 = next(r for r in rows if r[0] == 0)[1]
    assert f1 == pytest.approx(envelope["bridge_modes"][0]["frequency_hz"][0], rel=1e-15)  # (the cell keeps 16 digits)


def test_text_that_looks_like_a_formula_stays_text(envelope):
    document = dict(envelope, case_name="=HYPERLINK(\"http://example.invalid\")", per_train={})
    book = load_workbook(io.BytesIO(results_xlsx(document)))
    cell = book["summary"]["B1"]
    assert cell.value == document["case_name"] and cell.data_type == "s"


def test_sheet_names_are_valid_and_unique():
    taken = {"summary", "results"}
    assert sheet_name("AVE [S-100]: 2/3?", taken) == "AVE _S-100__ 2_3_"
    assert sheet_name("Results", taken) == "Results~2"
    long = "x" * 40
    assert sheet_name(long, taken) == "x" * 31 and len(sheet_name(long, taken)) == 31
