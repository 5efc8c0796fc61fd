"""The results as a spreadsheet (xlsx, openpyxl): what an engineer pastes into a calculation.

Sheets:

* ``summary`` — case name, software version, case SHA-256, bridge frequencies, the code checks (speeds in
  m/s and km/h), the convergence check's changes against their tolerances (where one was run) and the
  warnings;
* ``results`` — one row per speed, one column per per-speed list (the CSV's columns, units in the headers,
  speed also in km/h); for a case over several trains this sheet is the envelope, with per statistic a
  column naming the governing train,
* and then one sheet per train (its own results, the same columns), named after the train.

Empty cells stand for null.  Text never starts a formula (it is written as text, not parsed).
"""

from __future__ import annotations

import io
import re

from openpyxl import Workbook
from openpyxl.styles import Font
from openpyxl.worksheet.worksheet import Worksheet

from solver.case.base import KMH_PER_MS
from solver.post.results import csv_columns

BOLD = Font(bold=True)
SHEET_NAME = re.compile(r"[\[\]:*?/\\]")


def sheet_name(name: str, taken: set[str]) -> str:
    """A valid, unused sheet name for ``name`` (at most 31 characters, none of ``[]:*?/\\``)."""
    base = SHEET_NAME.sub("_", name)[:31] or "train"
    out, k = base, 1
    while out.lower() in taken:
        k += 1
        out = f"{base[:31 - len(str(k)) - 1]}~{k}"
    taken.add(out.lower())
    return out


def columns(document: dict) -> list[tuple[str, list]]:
    """(header with unit, per-speed values): the CSV's columns with the speed in km/h after the speed in m/s
    and, for an envelope, the governing train of every statistic after it."""
    out = []
    for header, values in csv_columns(document):
        out.append((header, values))
        if header == "speed [m/s]":
            out.append(("speed [km/h]", [v * KMH_PER_MS for v in values]))
            continue
        name, quantity, stat = header.split(" [")[0].rsplit(".", 2) if header.count(".") >= 2 else ("", "", "")
        trains = document["monitors"].get(name, {}).get(quantity, {}).get("governing_train", {}).get(stat)
        if trains is not None:
            out.append((f"{name}.{quantity}.{stat} governing train", trains))
    return out


def _table(sheet: Worksheet, cols: list[tuple[str, list]]) -> None:
    sheet.append([header for header, _ in cols])
    for cell in sheet[1]:
        cell.font = BOLD
    for i in range(len(cols[0][1])):
        sheet.append([values[i] for _, values in cols])
    sheet.freeze_panes = "C2"
    for k, (header, _) in enumerate(cols, start=1):
        sheet.column_dimensions[sheet.cell(1, k).column_letter].width = max(12, min(40, len(header) + 2))


def _summary(sheet: Worksheet, document: dict) -> None:
    solver = document.get("solver", {})
    rows = [["case", document["case_name"]], ["software", f"ttbi {solver.get('version', '')}"],
            ["case SHA-256", document.get("case_sha256", "")], ["degrees of freedom", solver.get("n_dof")],
            [], ["bridge", "f1 [Hz]", "f2 [Hz]", "f3 [Hz]"]]
    rows += [[m["bridge"], *m["frequency_hz"][:3]] for m in document["bridge_modes"]]
    checks = document.get("checks")
    if checks:
        rows += [[], ["check", "clause", "unit", "limit", "value", "speed [m/s]", "speed [km/h]", "monitor", "train",
                      "status"]]
        rows += [[it["id"], it["clause"], it["unit"], it["limit"], it["value"], it["speed"],
                  None if it["speed"] is None else it["speed"] * KMH_PER_MS, it["monitor"], it.get("train"),
                  it["status"]]
                 for it in checks["items"]]
    convergence = document.get("convergence")
    if convergence:
        rows += [[], ["convergence", "monitor", "quantity", "stat", "speed [m/s]", "train", "change Δt/2 [-]",
                      "change l/2 [-]", "tolerance [-]", "exceeded"]]
        rows += [[it["group"], it["monitor"], it["quantity"], it["stat"], it["speed"], it.get("train"),
                  it["change_dt_half"], it["change_l_half"], it["tolerance"], it["exceeded"]]
                 for it in convergence["items"]]
    if document["warnings"]:
        rows += [[], ["warnings"], *[[w] for w in document["warnings"]]]
    for row in rows:
        sheet.append(row)
    for row in sheet.iter_rows():
        if row and row[0].value in ("case", "bridge", "check", "convergence", "warnings"):
            for cell in row:
                cell.font = BOLD
    sheet.column_dimensions["A"].width = 34
    sheet.column_dimensions["B"].width = 30


def _as_text(book: Workbook) -> None:
    """Every cell that openpyxl took for a formula (text starting with ``=``) kept as the text it is."""
    for sheet in book.worksheets:
        for row in sheet.iter_rows():
            for cell in row:
                if cell.data_type == "f":
                    cell.data_type = "s"


def results_xlsx(document: dict) -> bytes:
    """The results document as an xlsx workbook (see the module docstring)."""
    book = Workbook()
    summary = book.active
    summary.title = "summary"
    _summary(summary, document)
    _table(book.create_sheet("results"), columns(document))
    taken = {"summary", "results"}
    for train, own in document.get("per_train", {}).items():
        _table(book.create_sheet(sheet_name(train, taken)), columns(own))
    _as_text(book)
    out = io.BytesIO()
    book.save(out)
    return out.getvalue()
