"""Several trains over one structure: each train's results and their envelope.

A case with ``trains: [...]`` (or ``"train": {"library": "HSLM-A"}``, the ten
HSLM-A1 … A10 of EN 1991-2) runs as one single-train case per train, each a
whole results document (``per_train``, keyed by train name).  The document's
own ``monitors`` are the envelope, per speed:

* ``max``, ``max_abs``, ``filtered_max_abs``, ``dmf`` and ``dmf_min``: the largest over the trains;
* ``min``: the smallest (most hogging) over the trains;
* ``static_max`` / ``static_min``: the extremes of the trains' static references (so the envelope's
  ``dmf[i]`` is the largest train DMF at that speed, not ``max[i] / static_max``);

and beside every such list ``governing_train[stat]`` names, per speed, the
train it comes from.  The envelope document carries the whole case (``case``, ``case_sha256``), each document of
``per_train`` its one-train case.  Code checks (:mod:`solver.post.checks`) read the envelope
and name the governing train.  A single-train case's document is unchanged.
"""

from __future__ import annotations

from solver.case import Case
from solver.post.checks import evaluate_checks
from solver.post.results import SAFETY_LISTS, with_case
from solver.post.safety import MAX_LOSSES

LARGEST = ("max", "max_abs", "filtered_max_abs", "dmf", "dmf_min")
SMALLEST = ("min",)


def speed_index(train: int, speed: int, n_speeds: int) -> int:
    """The index k = t·S + j of speed ``speed`` (j) of train ``train`` (t) in a job over several trains, each
    run over the same ``n_speeds`` (S) speeds; a one-train job has t = 0 and k = j."""
    return train * n_speeds + speed


def train_and_speed(k: int, n_speeds: int) -> tuple[int, int]:
    """(t, j) of the speed index k = t·S + j (:func:`speed_index`)."""
    return divmod(k, n_speeds)


def _pick(values: list, better) -> tuple:
    """(best value, index) over the non-null ``values``, or (None, None)."""
    best, where = None, None
    for k, v in enumerate(values):
        if v is not None and (best is None or better(v, best)):
            best, where = v, k
    return best, where


def _envelope_block(blocks: list[tuple[str, dict]]) -> dict:
    names = [n for n, _ in blocks]
    first = blocks[0][1]
    out = {k: v for k, v in first.items() if not isinstance(v, list)}
    governing = {}
    for stat in LARGEST + SMALLEST:
        if stat not in first:
            continue
        better = (lambda a, b: a > b) if stat in LARGEST else (lambda a, b: a < b)
        values, trains = [], []
        for i in range(len(first[stat])):
            v, k = _pick([b[stat][i] for _, b in blocks], better)
            values.append(v)
            trains.append(None if k is None else names[k])
        out[stat], governing[stat] = values, trains
    if "static_max" in first:
        out["static_max"] = max(b["static_max"] for _, b in blocks)
        out["static_min"] = min(b["static_min"] for _, b in blocks)
    out["governing_train"] = governing
    return out


def envelope_document(case: Case, documents: list[tuple[str, dict]]) -> dict:
    """The results document of a several-train case from its trains' documents ``(name, document)``."""
    first = documents[0][1]
    monitors = {}
    for name in dict.fromkeys(m for _, d in documents for m in d["monitors"]):
        have = [(t, d["monitors"][name]) for t, d in documents if name in d["monitors"]]
        entry = {k: v for k, v in have[0][1].items() if not isinstance(v, dict)}
        for quantity in ("displacement", "acceleration", "moment"):
            if quantity in have[0][1]:
                entry[quantity] = _envelope_block([(t, e[quantity]) for t, e in have if quantity in e])
        monitors[name] = entry
    contact = {"unit": "N", "over": first["contact"]["over"]}
    for key in ("min_force", "max_force", "track_min_force", "track_max_force"):
        better = (lambda a, b: a < b) if "min" in key else (lambda a, b: a > b)
        contact[key] = [_pick([d["contact"][key][i] for _, d in documents], better)[0]
                        for i in range(len(first["speeds"]))]
    document = {
        "schema": first["schema"], "case_name": case.name, "bridge_modes": first["bridge_modes"],
        "resonance": [dict(r, train=t) for t, d in documents for r in d["resonance"]],
        "speeds": first["speeds"], "monitors": monitors, "contact": contact,
        "running_safety": _running_safety(documents),
        "warnings": _grouped_warnings(documents),
        "solver": {k: first["solver"][k] for k in ("version", "n_dof") if k in first["solver"]}
        | ({"solution": first["solver"]["solution"]} if "solution" in first["solver"] else {}),
        "envelope": {"trains": [t for t, _ in documents],
                     "rule": "per speed the largest max, max_abs, filtered_max_abs, dmf and dmf_min over the trains "
                             "and the smallest min; static_max/static_min are the extremes of the trains' static "
                             "references, so dmf is the largest train DMF; governing_train names the train"},
        "trains": [dict(d.get("train", {}), name=t) for t, d in documents],
        "per_train": {t: d for t, d in documents},
    }
    if "acceleration_filter" in first:
        document["acceleration_filter"] = first["acceleration_filter"]
    if case.checks is not None:
        document["checks"] = evaluate_checks(case, document)
    return with_case(document, case)


def _running_safety(documents: list[tuple[str, dict]]) -> dict | None:
    """The trains' running safety: per speed the largest of each list over the trains (``governing_train``
    names the train of each), and the longest contact losses of all, each naming its train; None where no train
    has vehicle DOFs."""
    have = [(t, d["running_safety"]) for t, d in documents if d.get("running_safety")]
    if not have:
        return None
    first = have[0][1]
    out = {k: v for k, v in first.items() if not isinstance(v, list)}
    out["governing_train"] = {}
    for key in SAFETY_LISTS:
        values, trains = [], []
        for i in range(len(first[key])):
            v, k = _pick([b[key][i] for _, b in have], lambda a, b: a > b)
            values.append(v)
            trains.append(None if k is None else have[k][0])
        out[key], out["governing_train"][key] = values, trains
    out["contact_loss_count"] = sum(b["contact_loss_count"] for _, b in have)
    losses = [{"train": t, **loss} for t, b in have for loss in b["contact_losses"]]
    out["contact_losses"] = sorted(losses, key=lambda loss: -loss["duration"])[:MAX_LOSSES]
    return out


def _grouped_warnings(documents: list[tuple[str, dict]]) -> list[str]:
    """Each train's warnings, one line per text with the trains it concerns (``all trains`` where all)."""
    by_text: dict[str, list[str]] = {}
    for t, d in documents:
        for w in d["warnings"]:
            by_text.setdefault(w, []).append(t)
    return [f"{'all trains' if len(ts) == len(documents) else ', '.join(ts)}: {w}" for w, ts in by_text.items()]
