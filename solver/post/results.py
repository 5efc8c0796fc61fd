"""The results document and its CSV form.

The document's shape is the JSON Schema ``results.schema.json`` beside this module (:func:`results_schema`,
``ttbi schema results``, ``GET /v1/schemas/results.json``); it carries the case as run and its SHA-256, so
that a report can be made from the document alone.  Assembled from per-speed results
(:func:`solver.sweep.solve_speed`) and the speed-independent summary (:func:`solver.sweep.case_summary`), so a service
that stores them separately assembles exactly what the CLI writes.

DMF = (maximum dynamic value)/static_max and, for hogging responses,
dmf_min = (minimum dynamic value)/static_min; a DMF whose static value is
zero (|static| < 1e-12 of the larger static extreme) is null.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from solver.case import Case
from solver.model import monitor_specs
from solver.model.trains import characteristic_length, resonance_speeds
from solver.post.checks import evaluate_checks
from solver.post.safety import MAX_LOSSES, UNLOADING_FILTER_HZ
from solver.post.signal import FILTER_ORDER, filter_record

SCHEMA = "ttbi.results/1"
UNITS = {"displacement": "m", "acceleration": "m/s^2", "moment": "N m"}
ZERO_STATIC = 1e-12
#: Resonance speeds v_n = d·f1/n of the document: n = 1 … RESONANCE_ORDERS.
RESONANCE_ORDERS = 10


def solver_version() -> str:
    try:
        return version("ttbi")
    except PackageNotFoundError:  # running from a source tree
        return "0+unknown"


@cache
def results_schema() -> dict:
    """The JSON Schema of the results document (``results.schema.json``, shipped with the package)."""
    return json.loads((Path(__file__).with_name("results.schema.json")).read_text(encoding="utf-8"))


def case_sha256(document: dict) -> str:
    """SHA-256 of a case document as canonical JSON (keys sorted, no spaces): the case's fingerprint."""
    return hashlib.sha256(json.dumps(document, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def with_case(document: dict, case: Case) -> dict:
    """``document`` with the case as run (defaults filled in) and its SHA-256 after the case name."""
    run = case.model_dump(mode="json")
    head = {k: document[k] for k in ("schema", "case_name")}
    return head | {"case": run, "case_sha256": case_sha256(run)} | {k: v for k, v in document.items()
                                                                     if k not in head}


def _ratio(values: list[float], static: float, scale: float) -> list[float | None]:
    if abs(static) < ZERO_STATIC * scale or scale == 0:
        return [None] * len(values)
    return [v / static for v in values]


def results_document(case: Case, summary: dict, per_speed: list[dict]) -> dict:
    """The results document for the per-speed results ``per_speed`` (any order; sorted by speed)."""
    per_speed = sorted(per_speed, key=lambda r: r["speed"])
    speeds = [r["speed"] for r in per_speed]
    monitors = {}
    for spec in monitor_specs(case):
        name = spec.name
        head = {k: v for k, v in spec.model_dump().items() if k != "name" and v is not None}
        entry = dict(head)
        static = summary["static"]["monitors"].get(name, {})
        for quantity in ("displacement", "moment"):
            if not per_speed or quantity not in per_speed[0]["monitors"][name]:
                continue
            maxima = [r["monitors"][name][quantity]["max"] for r in per_speed]
            minima = [r["monitors"][name][quantity]["min"] for r in per_speed]
            block = {"unit": UNITS[quantity], "max": maxima, "min": minima}
            if quantity in static:
                s_max, s_min = static[quantity]["static_max"], static[quantity]["static_min"]
                scale = max(abs(s_max), abs(s_min))
                block.update(static_max=s_max, static_min=s_min,
                             dmf=_ratio(maxima, s_max, scale), dmf_min=_ratio(minima, s_min, scale))
            entry[quantity] = block
        if per_speed:
            entry["acceleration"] = {"unit": UNITS["acceleration"],
                                     "max_abs": [r["monitors"][name]["acceleration"]["max_abs"] for r in per_speed]}
            if "filtered_max_abs" in per_speed[0]["monitors"][name]["acceleration"]:  # deck: filtered beside raw
                entry["acceleration"]["filtered_max_abs"] = [r["monitors"][name]["acceleration"]["filtered_max_abs"]
                                                             for r in per_speed]
                entry["acceleration"]["filter_cutoff_hz"] = per_speed[0]["monitors"][name]["acceleration"][
                    "filter_cutoff_hz"]
        monitors[name] = entry
    document = {
        "schema": SCHEMA,
        "case_name": case.name,
        "bridge_modes": summary["bridge_modes"],
        "resonance": [resonance(case, summary["bridge_modes"])],
        "speeds": speeds,
        "monitors": monitors,
        "contact": {"unit": "N", "over": "wheels above the bridges",
                    "min_force": [r["contact"]["min"] for r in per_speed],
                    "max_force": [r["contact"]["max"] for r in per_speed],
                    "track_min_force": [r["contact_track"]["min"] for r in per_speed],
                    "track_max_force": [r["contact_track"]["max"] for r in per_speed]},
        "running_safety": running_safety_block(per_speed),
        "warnings": summary["warnings"] + grouped_warnings(per_speed),
        "solver": {"version": solver_version(), "n_dof": summary["n_dof"], "n_wheels": summary["n_wheels"],
                   "time_steps": [r["time_steps"] for r in per_speed], "dt": [r["dt"] for r in per_speed],
                   "static_positions": summary["static"]["positions"]},
    }
    if per_speed and per_speed[0].get("solution"):  # the modal fast path (finite-element documents as before)
        document["solver"]["solution"] = per_speed[0]["solution"]
    if summary.get("train"):  # optional keys: the train, and the irregularity (its kind and seed) where there is one
        document["train"] = summary["train"]
    if summary.get("irregularity"):
        document["irregularity"] = summary["irregularity"]
    if any("filter_cutoff_hz" in e.get("acceleration", {}) for e in monitors.values()):
        document["acceleration_filter"] = filter_record(summary["bridge_modes"])
    if case.checks is not None:
        document["checks"] = evaluate_checks(case, document)
    return with_case(document, case)


def resonance(case: Case, bridge_modes: list[dict]) -> dict:
    """The resonance speeds of a one-train case: v_n = d·f1/n [m/s], n = 1 … :data:`RESONANCE_ORDERS`, for the
    first natural frequency f1 [Hz] of each bridge and the distance d [m] at which the train's loads repeat
    (:func:`solver.model.trains.characteristic_length`); ``d`` null, and no bridges, where the train has none
    (``how`` says why)."""
    d, how = characteristic_length(case)
    bridges = [] if d is None else [{"bridge": m["bridge"], "f1": m["frequency_hz"][0],
                                     "speeds": resonance_speeds(d, m["frequency_hz"][0], RESONANCE_ORDERS)}
                                    for m in bridge_modes]
    return {"d": d, "how": how, "bridges": bridges}


#: The per-speed lists of the running-safety block, with their units.
SAFETY_LISTS = {"unloading_ratio": "-", "unloading_ratio_raw": "-", "max_contact_force": "N", "contact_loss_time": "s"}


def running_safety_block(per_speed: list[dict]) -> dict | None:
    """The document's ``running_safety``: per speed the lists of :func:`solver.post.safety.running_safety` and
    the longest contact losses over all speeds (each with its speed); None for moving forces (no speed has one).
    Speeds stored before running safety was reported have none either."""
    blocks = [r.get("running_safety") for r in per_speed]
    if all(b is None for b in blocks):
        return None
    out: dict = {"over": "wheels of vehicles with DOFs above the bridges",
                 "filter": {"type": "butterworth_lowpass", "order": FILTER_ORDER, "zero_phase": True,
                            "cutoff_hz": UNLOADING_FILTER_HZ, "applies_to": "unloading_ratio"}}
    out["units"] = dict(SAFETY_LISTS)
    for key in SAFETY_LISTS:
        out[key] = [None if b is None else b[key] for b in blocks]
    losses = [{"speed": r["speed"], **loss} for r, b in zip(per_speed, blocks) if b for loss in b["contact_losses"]]
    out["contact_loss_count"] = sum(b["contact_loss_count"] for b in blocks if b)
    out["contact_losses"] = sorted(losses, key=lambda loss: -loss["duration"])[:MAX_LOSSES]
    return out


def grouped_warnings(per_speed: list[dict]) -> list[str]:
    """One line per kind of per-speed warning, with the speeds where it occurs."""
    by_code: dict[str, tuple[str, list[float]]] = {}
    for r in per_speed:
        for w in r["warnings"]:
            by_code.setdefault(w["code"], (w["text"], []))[1].append(r["speed"])
    lines = []
    for text, speeds in by_code.values():
        where = (f"{speeds[0]:g} m/s" if len(speeds) == 1
                 else f"{len(speeds)} speeds from {speeds[0]:g} to {speeds[-1]:g} m/s")
        lines.append(f"{text} (at {where})")
    return lines


def csv_columns(document: dict) -> list[tuple[str, list]]:
    """(header, per-speed values) of every per-speed list in the document."""
    cols: list[tuple[str, list]] = [("speed [m/s]", document["speeds"])]
    for name, entry in document["monitors"].items():
        for quantity in ("displacement", "acceleration", "moment"):
            block = entry.get(quantity)
            if not block:
                continue
            for key in ("max", "min", "max_abs", "filtered_max_abs", "dmf", "dmf_min"):
                if key in block:
                    unit = "-" if key.startswith("dmf") else block["unit"]
                    cols.append((f"{name}.{quantity}.{key} [{unit}]", block[key]))
    for key in ("min_force", "max_force", "track_min_force", "track_max_force"):
        cols.append((f"contact.{key} [N]", document["contact"][key]))
    if safety := document.get("running_safety"):
        cols += [(f"running_safety.{key} [{unit}]", safety[key]) for key, unit in SAFETY_LISTS.items()]
    return cols


def results_csv(document: dict) -> str:
    """The per-speed lists as CSV, one row per speed; empty cells for null."""
    cols = csv_columns(document)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([header for header, _ in cols])
    for i in range(len(document["speeds"])):
        writer.writerow(["" if (v := values[i]) is None or (isinstance(v, float) and not math.isfinite(v)) else repr(v)
                         for _, values in cols])
    return out.getvalue()
