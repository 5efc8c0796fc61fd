"""A train given by its axles, read from CSV: one axle a line, its position x [m] behind the first axle and its
static load [N] (the ``{"axles": [{"x", "load"}, …]}`` train of :class:`solver.case.schema.AxleTrain`)::

    x [m], load [N]
    0.0, 172100
    3.0, 172100
    14.0, 170700

The header is optional: where neither field of the first line is a number, it names the columns, ``x`` and
``load`` (a unit in brackets allowed), in either order; without it the columns are x, then load.  Fields are
separated by commas, semicolons or tabs; blank lines and lines starting with ``#`` are skipped.  Every error
names the line of the file it is on (counting from 1, blank lines included), so a spreadsheet's export is fixed
where it is.
"""

from __future__ import annotations

import math
import re

from pydantic import ValidationError

from solver.case.schema import AxleTrain, CaseError, describe_errors

COLUMNS = ("x", "load")
#: At most this many errors are listed (a file in the wrong format would otherwise give one per line).
MAX_ERRORS = 20
_SEPARATOR = re.compile(r"[,;\t]")


def _problem(line: int | None, msg: str) -> dict:
    return {"loc": ["csv"], "path": "$.csv", "msg": msg if line is None else f"line {line}: {msg}"}


def _shown(field: str, width: int = 40) -> str:
    """A field of the file as an error quotes it (a long one cut)."""
    return repr(field if len(field) <= width else field[:width] + "…")


def _number(field: str) -> float | None:
    try:
        value = float(field)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def _columns(line: int, fields: list[str]) -> tuple[int, int] | dict:
    """Where x and load are, from a header line; or the problem with it."""
    names = [re.sub(r"\s*[\[(].*$", "", f).strip().lower() for f in fields]
    if sorted(names) != sorted(COLUMNS):
        return _problem(line, "a header names the two columns x [m] and load [N], not "
                              + ", ".join(_shown(f) for f in fields))
    return names.index("x"), names.index("load")


def _rows(text: str) -> list[tuple[int, list[str]]]:
    """(line number, fields) of every line that is not blank or a comment."""
    return [(n, [f.strip() for f in _SEPARATOR.split(line)]) for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]


def axle_train_from_csv(text: str, name: str | None = None) -> dict:
    """The train ``{"name", "axles": [{"x", "load"}, …]}`` of the CSV ``text`` (see the module docstring), valid
    as a case's train (x = 0 first, increasing, loads positive).

    Raises
    ------
    CaseError
        At ``$.csv``, one entry per problem, each naming its line.
    """
    rows = _rows(text)
    if not rows:
        raise CaseError([_problem(None, "no axles: the file has no line with x [m] and load [N]")])
    order: tuple[int, int] = (0, 1)
    if len(rows[0][1]) == 2 and all(_number(f) is None for f in rows[0][1]):
        header = _columns(*rows[0])
        if isinstance(header, dict):
            raise CaseError([header])
        order, rows = header, rows[1:]
    axles, lines, problems = [], [], []
    for n, fields in rows:
        if len(fields) != 2:
            problems.append(_problem(n, f"{len(fields)} fields, expected 2: x [m] and load [N]"))
            continue
        values = {column: fields[i] for column, i in zip(COLUMNS, order)}
        bad = [f"{column} {_shown(value)} is not a number" for column, value in values.items()
               if _number(value) is None]
        if bad:
            problems.append(_problem(n, "; ".join(bad)))
            continue
        axles.append({column: _number(value) for column, value in values.items()})
        lines.append(n)
    if not problems and not axles:
        problems.append(_problem(None, "no axles: the file has a header and no axle after it"))
    if problems:
        raise CaseError(problems[:MAX_ERRORS])
    train = {"name": name, "axles": axles} if name else {"axles": axles}
    try:
        AxleTrain.model_validate(train)
    except ValidationError as exc:
        raise CaseError([_validation_problem(e, lines) for e in describe_errors(exc)][:MAX_ERRORS]) from None
    return train


def _validation_problem(error: dict, lines: list[int]) -> dict:
    """An error of the train's rules (``axles[k].x`` …) at the line that axle came from."""
    loc = error["loc"]
    if len(loc) >= 2 and loc[0] == "axles" and isinstance(loc[1], int):
        field = f"{loc[2]}: " if len(loc) > 2 else ""
        return _problem(lines[loc[1]], f"{field}{error['msg']}")
    return _problem(None, f"{error['path'].removeprefix('$.')}: {error['msg']}")
