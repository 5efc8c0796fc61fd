"""Parametric studies: a base case and a list of variations, each variation one whole case.

A study document (``POST /v1/studies``, ``ttbi study``, ``examples/studies/*.json``)::

    {"name": "Example 3: bridge damping",
     "base_example": "lou2007-ex1-full",          # or "base": {case} or (API only) "base_case_id": "..."
     "speeds": {"start": 10, "stop": 200, "step": 2},   # optional: every variant's speeds
     "variations": [
        {"label": "ζ = 0",    "set": {"bridges[0].damping_ratio": 0.0}},
        {"label": "ζ = 0.02", "set": {}},
        {"label": "ζ = 0.04", "set": {"bridges[0].damping_ratio": 0.04}}]}

``set`` maps a path to a value: dotted keys and ``[i]`` list indices from the
case's top (``vehicle.model``, ``bridges[0].damping_ratio``); the value
replaces what is there (a whole object or list too: ``"bridges": [...]``).
The last key may be new (an optional field); every key before it and every
index must exist.  Each variant is then validated as a whole case, and its
name becomes ``<base name> [<label>]`` unless ``set`` gives ``name``.

Errors come as one list (``{"loc", "path", "msg"}``, like a case's), each
naming the variation index, e.g. ``$.variations[1].case.bridges[0].damping_ratio``.
"""

from __future__ import annotations

import copy
import json
import re
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

from pydantic import ValidationError

import solver
from solver.case import SpeedRange, json_path
from app.service import parse_servable_case

MAX_VARIATIONS = 20
FIELDS = {"name", "description", "base", "base_case_id", "base_example", "speeds", "variations"}
_ROOTS = (Path(__file__).resolve().parents[2] / "examples", Path("examples"))
_STEP = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_]*)|\[(-?\d+)\]")


def _error(loc: list, msg: str) -> dict:
    return {"loc": loc, "path": json_path(tuple(loc)), "msg": msg}


def example_folder(kind: str) -> Path | None:
    """``examples/<kind>`` beside the source tree, or in the working directory (the Docker image)."""
    return next((root / kind for root in _ROOTS if (root / kind).is_dir()), None)


@lru_cache(maxsize=1)
def example_studies() -> tuple[tuple[str, dict], ...]:
    """``(id, study document)`` of each ``examples/studies/*.json``, by file name."""
    folder = example_folder("studies")
    return tuple((p.stem, json.loads(p.read_text(encoding="utf-8"))) for p in sorted(folder.glob("*.json"))) \
        if folder else ()


def example_case(name: str) -> dict | None:
    """The shipped case ``examples/cases/<name>.json``, or None."""
    folder = example_folder("cases")
    if folder is None or not re.fullmatch(r"[A-Za-z0-9._-]+", name) or not (folder / f"{name}.json").is_file():
        return None
    return json.loads((folder / f"{name}.json").read_text(encoding="utf-8"))


def parse_path(text: str) -> list[str | int] | None:
    """``"bridges[0].damping_ratio"`` → ``["bridges", 0, "damping_ratio"]``; None if malformed."""
    steps, pos = [], 0
    while pos < len(text):
        m = _STEP.match(text, pos)
        if m is None or (pos == 0 and text.startswith(".")):
            return None
        steps.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    return steps if steps and isinstance(steps[0], str) else None


def apply_set(document: dict, path: str, value: Any) -> str | None:
    """Set ``path`` of ``document`` to a copy of ``value`` in place; a message when the path is not there."""
    steps = parse_path(path)
    if steps is None:
        return "malformed path: use keys and [index], e.g. bridges[0].damping_ratio"
    node: Any = document
    for depth, step in enumerate(steps):
        last = depth == len(steps) - 1
        where = json_path(tuple(steps[:depth])) if depth else "the case"
        if isinstance(step, int):
            if not isinstance(node, list):
                return f"{where} is not a list"
            if not -len(node) <= step < len(node):
                return f"{where} has {len(node)} elements: no index {step}"
        elif not isinstance(node, dict):
            return f"{where} is not an object"
        elif not last and node.get(step) is None:
            return f"{where} has no {step!r}"
        if last:
            node[step] = copy.deepcopy(value)
        else:
            node = node[step]
    return None


def _prefixed(errors: list[dict], *prefix) -> list[dict]:
    return [_error([*prefix, *e["loc"]], e["msg"]) for e in errors]


def expand(study: Any, resolve_case_id: Callable[[str], dict | None] | None = None) -> tuple[dict, list[dict]]:
    """Check a study document and build its variants.

    Returns ``(study, variants)``: the study with its base resolved to ``"base"``
    (a case document), and per variation ``{"index", "label", "case": Case,
    "document": dict}``.  ``resolve_case_id`` gives a stored case's document
    (None: no such case; without it ``base_case_id`` is refused).

    Raises
    ------
    solver.CaseError
        With every problem of the study and of each variant.
    """
    if not isinstance(study, dict):
        raise solver.CaseError([_error([], "the study must be a JSON object")])
    errors = [_error([k], "unknown field (use name, description, base, base_case_id, base_example, speeds, "
                          "variations)") for k in sorted(set(study) - FIELDS)]
    name = study.get("name")
    if not isinstance(name, str) or not name.strip() or len(name) > 200:
        errors.append(_error(["name"], "the study needs a name (text of 1 to 200 characters)"))
    given = [k for k in ("base", "base_case_id", "base_example") if study.get(k) is not None]
    base = None
    if len(given) != 1:
        errors.append(_error([], "give exactly one of base (a case document), base_case_id (a stored case) "
                                 "and base_example (a shipped example case)"))
    elif given[0] == "base":
        base = study["base"]
        if not isinstance(base, dict):
            errors.append(_error(["base"], "the base must be a case document (an object)"))
            base = None
    elif not isinstance(study[given[0]], str):
        errors.append(_error([given[0]], "must be a string"))
    elif given[0] == "base_example":
        base = example_case(study["base_example"])
        if base is None:
            errors.append(_error(["base_example"], f"no shipped example case {study['base_example']!r}"))
    elif resolve_case_id is None:
        errors.append(_error(["base_case_id"], "a stored case is only known to the service: give base or "
                                               "base_example"))
    else:
        base = resolve_case_id(study["base_case_id"])
        if base is None:
            errors.append(_error(["base_case_id"], "no such case"))
    speeds = study.get("speeds")
    if speeds is not None:
        try:
            speeds = SpeedRange.model_validate(speeds).model_dump(mode="json")
        except ValidationError as exc:  # described as the solver does
            errors += _prefixed(solver.case.describe_errors(exc), "speeds")
    variations = study.get("variations")
    if not isinstance(variations, list) or not 1 <= len(variations) <= MAX_VARIATIONS:
        errors.append(_error(["variations"], f"a list of 1 to {MAX_VARIATIONS} variations"))
        variations = []
    labels = [v.get("label") if isinstance(v, dict) else None for v in variations]
    variants = []
    for i, variation in enumerate(variations):
        loc = ["variations", i]
        if not isinstance(variation, dict):
            errors.append(_error(loc, "a variation is an object with label and set"))
            continue
        for key in sorted(set(variation) - {"label", "set"}):
            errors.append(_error([*loc, key], "unknown field (use label and set)"))
        label, setters = variation.get("label"), variation.get("set", {})
        if not isinstance(label, str) or not label.strip() or len(label) > 100:
            errors.append(_error([*loc, "label"], "a label of 1 to 100 characters"))
            label = f"variant {i}"
        elif labels.count(label) > 1:
            errors.append(_error([*loc, "label"], f"the label {label!r} names another variation too"))
        if not isinstance(setters, dict):
            errors.append(_error([*loc, "set"], "an object of path: value"))
            continue
        if base is None:
            continue
        document = copy.deepcopy(base)
        bad = False
        for path, value in setters.items():
            if (problem := apply_set(document, path, value)) is not None:
                errors.append({"loc": [*loc, "set", path], "path": f"$.variations[{i}].set[{json.dumps(path)}]",
                               "msg": f"variant {i} ({label}): {problem}"})
                bad = True
        if bad:
            continue
        if "name" not in setters and isinstance(document.get("name"), str):
            document["name"] = f"{document['name']} [{label}]"[:200]
        if speeds is not None and isinstance(document.get("analysis"), dict):
            document["analysis"]["speeds"] = speeds
        try:
            case = parse_servable_case(document, several_trains=False)
        except solver.CaseError as exc:
            errors += [_error([*loc, "case", *e["loc"]], f"variant {i} ({label}): {e['msg']}") for e in exc.errors]
            continue
        variants.append({"index": i, "label": label, "case": case, "document": case.model_dump(mode="json")})
    if errors:
        raise solver.CaseError(errors)
    resolved = {k: v for k, v in study.items() if k not in ("base_case_id", "base_example")}
    return {**resolved, "base": base}, variants


# --- the comparison ----------------------------------------------------------------

STATS = ("dmf", "dmf_min", "max", "min", "max_abs")


def figure_specs(documents: list[dict]) -> list[dict]:
    """``{"name", "monitor", "quantity", "stat"}`` of each overlay every document can draw
    (``<monitor>-<quantity>-<stat>``): per monitor and quantity the DMF where there is one, max |a| for
    accelerations, else the maximum."""
    if not documents:
        return []
    specs = []
    for monitor, entry in documents[0]["monitors"].items():
        for quantity in ("displacement", "acceleration", "moment"):
            blocks = [d["monitors"].get(monitor, {}).get(quantity) for d in documents]
            if not all(isinstance(b, dict) for b in blocks):
                continue
            for stat in ("dmf", "max_abs", "max"):
                if all(any(v is not None for v in b.get(stat) or []) for b in blocks):
                    specs.append({"name": f"{monitor}-{quantity}-{stat}", "monitor": monitor, "quantity": quantity,
                                  "stat": stat})
                    break
    return specs


def parse_figure_name(name: str) -> tuple[str, str, str] | None:
    """``bridge_mid-displacement-dmf`` → ``("bridge_mid", "displacement", "dmf")``."""
    parts = name.rsplit("-", 2)
    if len(parts) != 3 or parts[1] not in ("displacement", "acceleration", "moment") or parts[2] not in STATS:
        return None
    return parts[0], parts[1], parts[2]


def draw_overlay(documents: list[dict], labels: list[str], name: str):
    """The overlay ``name`` (``<monitor>-<quantity>-<stat>``), one line per variant, on new matplotlib axes.

    Raises
    ------
    KeyError
        If the name is malformed or a document lacks that monitor, quantity or statistic.
    """
    from solver.post import plots

    parsed = parse_figure_name(name)
    if parsed is None:
        raise KeyError(f"no figure {name!r}")
    return plots.plot_compare(documents, *parsed, labels=labels)


def render_overlay(documents: list[dict], labels: list[str], name: str, fmt: str) -> bytes:
    """The overlay ``name`` as PNG or SVG bytes (:func:`draw_overlay`)."""
    from solver.post import plots

    return plots.figure_bytes(draw_overlay(documents, labels, name).figure, fmt)


def variant_folder(index: int, label: str) -> str:
    """``<index>-<label as letters, digits and dashes>``, e.g. ``2-0-04`` for ``ζ = 0.04``."""
    slug = re.sub(r"[^A-Za-z0-9]+", "-", label).strip("-").lower()[:40]
    return f"{index}-{slug}" if slug else str(index)


def write_comparison(study: dict, variants: list[dict], documents: list[dict], out: Path) -> list[Path]:
    """``comparison.json`` (labels, folders, figures) and ``figures/<name>.png|svg`` in ``out``;
    returns the figure paths."""
    labels = [v["label"] for v in variants]
    specs = figure_specs(documents)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    written = []
    for spec in specs:
        for fmt in ("png", "svg"):
            path = figures / f"{spec['name']}.{fmt}"
            path.write_bytes(render_overlay(documents, labels, spec["name"], fmt))
            written.append(path)
    summary = {"name": study["name"], "labels": labels,
               "variants": [{"index": v["index"], "label": v["label"], "folder": variant_folder(v["index"], v["label"]),
                             "case_name": v["case"].name} for v in variants],
               "figures": [spec["name"] for spec in specs]}
    (out / "comparison.json").write_text(json.dumps(summary, ensure_ascii=False, indent=1) + "\n", encoding="utf-8")
    return written
