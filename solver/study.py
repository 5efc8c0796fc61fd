"""Parametric studies: a base case and a list of variations, each variation one whole case.

A study document (``ttbi study``, ``POST /v1/studies``, ``examples/studies/*.json``)::

    {"name": "Example 3: bridge damping",
     "base_example": "lou2007-ex1-full",          # or "base": {case} or (service only) "base_case_id": "..."
     "speeds": {"start": 10, "stop": 200, "step": 2},   # optional: every variant's speeds
     "variations": [
        {"label": "ζ = 0",    "set": {"bridges[0].damping_ratio": 0.0}},
        {"label": "ζ = 0.02", "set": {}},
        {"label": "ζ = 0.04", "set": {"bridges[0].damping_ratio": 0.04}}]}

``set`` maps a path to a value: dotted keys and ``[i]`` list indices from the
case's top (``vehicle.model``, ``bridges[0].damping_ratio``); the value
replaces what is there (a whole object or list too: ``"bridges": [...]``).
The last key may be new (an optional field); every key before it and every
index must exist.  Each variant is then validated as a whole case
(:func:`solver.case.parse_case`; one train or an envelope over several), and its name becomes
``<base name> [<label>]`` unless ``set`` gives ``name``.

Errors come as one list (``{"loc", "path", "msg"}``, like a case's), each
naming the variation index, e.g. ``$.variations[1].case.bridges[0].damping_ratio``.

The comparison of the variants' results documents: :func:`figure_specs` (the
overlays every variant can draw), :func:`draw_overlay` (one of them, one line
per variant) and :func:`write_comparison` (``comparison.json`` and the figures,
for ``ttbi study``).
"""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any, TypedDict

from matplotlib.axes import Axes
from pydantic import ValidationError

from solver.case import Case, CaseError, SpeedRange, describe_errors, json_path, parse_case
from solver.post import plots

MAX_VARIATIONS = 20
FIELDS = {"$schema", "name", "description", "base", "base_case_id", "base_example", "speeds", "variations"}
QUANTITIES = ("displacement", "acceleration", "moment")
STATS = ("dmf", "dmf_min", "max", "min", "max_abs")
_ROOTS = (Path(__file__).resolve().parents[1] / "examples", Path("examples"))
_STEP = re.compile(r"\.?([A-Za-z_][A-Za-z0-9_]*)|\[(-?\d+)\]")


class Variant(TypedDict):
    """One variation of a study, validated: its index in ``variations``, label, case and case document."""

    index: int
    label: str
    case: Case
    document: dict


def _error(loc: list, msg: str) -> dict:
    return {"loc": loc, "path": json_path(tuple(loc)), "msg": msg}


def example_folder(kind: str) -> Path | None:
    """``examples/<kind>`` (``cases``, ``studies``) beside the source tree, or in the working directory
    (the Docker image copies ``examples/`` there); None when neither has it."""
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
    steps: list[str | int] = []
    pos = 0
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


def _base(study: dict, resolve_case_id: Callable[[str], dict | None] | None, errors: list[dict]) -> dict | None:
    """The base case document of the study (``base``, ``base_example`` or ``base_case_id``); its problems are
    appended to ``errors``."""
    given = [k for k in ("base", "base_case_id", "base_example") if study.get(k) is not None]
    if len(given) != 1:
        errors.append(_error([], "give exactly one of base (a case document), base_case_id (a stored case) "
                                 "and base_example (a shipped example case)"))
        return None
    key = given[0]
    if key == "base":
        if isinstance(study["base"], dict):
            return study["base"]
        errors.append(_error(["base"], "the base must be a case document (an object)"))
    elif not isinstance(study[key], str):
        errors.append(_error([key], "must be a string"))
    elif key == "base_example":
        if (base := example_case(study["base_example"])) is not None:
            return base
        errors.append(_error(["base_example"], f"no shipped example case {study['base_example']!r}"))
    elif resolve_case_id is None:
        errors.append(_error(["base_case_id"], "a stored case is only known to the service: give base or "
                                               "base_example"))
    elif (base := resolve_case_id(study["base_case_id"])) is not None:
        return base
    else:
        errors.append(_error(["base_case_id"], "no such case"))
    return None


def _variant(i: int, variation: Any, labels: list, base: dict | None, speeds: dict | None,
             errors: list[dict]) -> Variant | None:
    """Variation ``i`` applied to ``base`` and validated; None (its problems appended to ``errors``) if it
    cannot be."""
    loc: list = ["variations", i]
    if not isinstance(variation, dict):
        errors.append(_error(loc, "a variation is an object with label and set"))
        return None
    for key in sorted(set(variation) - {"label", "set"}):
        errors.append(_error([*loc, key], "unknown field (use label and set)"))
    label, setters = variation.get("label"), variation.get("set", {})
    if not isinstance(label, str) or not label.strip() or len(label) > 100 or not label.isprintable():
        errors.append(_error([*loc, "label"], "a label of 1 to 100 printable characters"))
        label = f"variant {i}"
    elif labels.count(label) > 1:
        errors.append(_error([*loc, "label"], f"the label {label!r} names another variation too"))
    if not isinstance(setters, dict):
        errors.append(_error([*loc, "set"], "an object of path: value"))
        return None
    if base is None:
        return None
    document = copy.deepcopy(base)
    bad = [(path, problem) for path, value in setters.items()
           if (problem := apply_set(document, path, value)) is not None]
    errors += [{"loc": [*loc, "set", path], "path": f"$.variations[{i}].set[{json.dumps(path)}]",
                "msg": f"variant {i} ({label}): {problem}"} for path, problem in bad]
    if bad:
        return None
    if "name" not in setters and isinstance(document.get("name"), str):
        document["name"] = f"{document['name']} [{label}]"[:200]
    if speeds is not None and isinstance(document.get("analysis"), dict):
        document["analysis"]["speeds"] = speeds
    try:
        case = parse_case(document)  # one train, or an envelope over several
    except CaseError as exc:
        errors += [_error([*loc, "case", *e["loc"]], f"variant {i} ({label}): {e['msg']}") for e in exc.errors]
        return None
    return {"index": i, "label": label, "case": case, "document": case.model_dump(mode="json")}


def expand(study: Any, resolve_case_id: Callable[[str], dict | None] | None = None) -> tuple[dict, list[Variant]]:
    """Check a study document and build its variants.

    Parameters
    ----------
    study : Any
        The study document (parsed JSON).
    resolve_case_id : callable, optional
        A stored case's document by its id (None: no such case); without it ``base_case_id`` is refused.

    Returns
    -------
    tuple of (dict, list of Variant)
        The study with its base resolved to ``"base"`` (a case document), and its variants in order.

    Raises
    ------
    solver.case.CaseError
        With every problem of the study and of each variant.
    """
    if not isinstance(study, dict):
        raise CaseError([_error([], "the study must be a JSON object")])
    errors = [_error([k], "unknown field (use name, description, base, base_case_id, base_example, speeds, "
                          "variations)") for k in sorted(set(study) - FIELDS)]
    name = study.get("name")
    if not isinstance(name, str) or not name.strip() or len(name) > 200:
        errors.append(_error(["name"], "the study needs a name (text of 1 to 200 characters)"))
    base = _base(study, resolve_case_id, errors)
    speeds = study.get("speeds")
    if speeds is not None:
        try:
            speeds = SpeedRange.model_validate(speeds).model_dump(mode="json")
        except ValidationError as exc:  # described as the solver does
            errors += [_error(["speeds", *e["loc"]], e["msg"]) for e in describe_errors(exc)]
    variations = study.get("variations")
    if not isinstance(variations, list) or not 1 <= len(variations) <= MAX_VARIATIONS:
        errors.append(_error(["variations"], f"a list of 1 to {MAX_VARIATIONS} variations"))
        variations = []
    labels = [v.get("label") if isinstance(v, dict) else None for v in variations]
    variants = [v for i, variation in enumerate(variations)
                if (v := _variant(i, variation, labels, base, speeds, errors)) is not None]
    if errors:
        raise CaseError(errors)
    resolved = {k: v for k, v in study.items() if k not in ("base_case_id", "base_example")}
    return {**resolved, "base": base}, variants


# --- the comparison ----------------------------------------------------------------

def figure_specs(documents: list[dict]) -> list[dict]:
    """``{"name", "monitor", "quantity", "stat"}`` of each overlay every document can draw
    (``<monitor>-<quantity>-<stat>``): per monitor and quantity the DMF where there is one, max |a| for
    accelerations, else the maximum."""
    if not documents:
        return []
    specs = []
    for monitor in documents[0]["monitors"]:
        for quantity in QUANTITIES:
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
    if len(parts) != 3 or parts[1] not in QUANTITIES or parts[2] not in STATS:
        return None
    return parts[0], parts[1], parts[2]


def draw_overlay(documents: list[dict], labels: list[str], name: str) -> Axes:
    """The overlay ``name`` (``<monitor>-<quantity>-<stat>``), one line per variant, on a new figure.

    Raises
    ------
    KeyError
        If the name is malformed or a document lacks that monitor, quantity or statistic.
    """
    parsed = parse_figure_name(name)
    if parsed is None:
        raise KeyError(f"no figure {name!r}")
    return plots.plot_compare(documents, *parsed, labels=labels)


def variant_folder(index: int, label: str) -> str:
    """``<index>-<label as letters, digits and dashes>``, e.g. ``2-0-04`` for ``ζ = 0.04``."""
    slug = re.sub(r"[^A-Za-z0-9]+", "-", label).strip("-").lower()[:40]
    return f"{index}-{slug}" if slug else str(index)


def write_comparison(study: dict, variants: list[Variant], documents: list[dict], out: Path) -> list[Path]:
    """``comparison.json`` (labels, folders, figures) and ``figures/<name>.png|svg`` in ``out``;
    returns the figure paths."""
    labels = [v["label"] for v in variants]
    specs = figure_specs(documents)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    written = []
    for spec in specs:
        fig = draw_overlay(documents, labels, spec["name"]).figure
        for fmt in plots.FORMATS:
            path = figures / f"{spec['name']}.{fmt}"
            path.write_bytes(plots.figure_bytes(fig, fmt))
            written.append(path)
    summary = {"name": study["name"], "labels": labels,
               "variants": [{"index": v["index"], "label": v["label"], "folder": variant_folder(v["index"], v["label"]),
                             "case_name": v["case"].name} for v in variants],
               "figures": [spec["name"] for spec in specs]}
    (out / "comparison.json").write_text(json.dumps(summary, ensure_ascii=False, indent=1) + "\n", encoding="utf-8")
    return written
