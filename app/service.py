"""What the routes do besides HTTP: validating job requests, sizing jobs, building result documents.

A job over several trains (``trains``, or the HSLM-A family) runs every train
at every speed: speed index ``t·S + j`` is train ``t`` at speed ``j``, and its
results document is the envelope of the trains' documents.

Speed-independent work is cached per process: the model of a case
(:func:`solver.build_model`) and its summary (:func:`solver.case_summary`,
computed once per job and stored with it), and the finished document of a
succeeded job (final, so it never goes stale).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import threading
from collections import OrderedDict
from typing import Any, Callable

from pydantic import ValidationError

import solver
from solver.case import SpeedRange, train_cases
from solver.post.envelope import envelope_document
from solver.sweep import time_grid
from app.core.config import Settings
from app.core.db import SUCCEEDED, JobRow
from app.models import JobCreate

CACHE_SIZE = 32


class LRU:
    """A small thread-safe least-recently-used cache."""

    def __init__(self, size: int = CACHE_SIZE):
        self.size, self.items, self.lock = size, OrderedDict(), threading.Lock()

    def get(self, key: str, make: Callable[[], Any]) -> Any:
        with self.lock:
            if key in self.items:
                self.items.move_to_end(key)
                return self.items[key]
        value = make()
        with self.lock:
            self.items[key] = value
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        return value


_summaries, _cases, _documents, _encoded = LRU(), LRU(), LRU(64), LRU(64)


def canonical_hash(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _prefixed(error: solver.CaseError, *prefix: str | int) -> list[dict]:
    out = []
    for e in error.errors:
        loc = [*prefix, *e["loc"]]
        out.append({"loc": loc, "path": solver.case.json_path(tuple(loc)), "msg": e["msg"]})
    return out


def parse_servable_case(data: Any, several_trains: bool = True) -> solver.Case:
    """:func:`solver.parse_case`; with ``several_trains=False`` (studies) a list of trains (an envelope
    over trains, which jobs run) is refused at ``$.trains``."""
    case = solver.parse_case(data)
    if case.several_trains and not several_trains:
        raise solver.CaseError([{"loc": ["trains"], "path": "$.trains",
                                 "msg": "a study runs one train per variant: submit an envelope over several "
                                        "trains (trains, or the HSLM-A family) as a job"}])
    return case


def read_job_request(body: Any) -> tuple[str | None, solver.Case | None, SpeedRange | None]:
    """``(case_id, case, speeds)`` of a ``POST /v1/jobs`` body; every problem at once as a CaseError."""
    if not isinstance(body, dict):
        raise solver.CaseError([{"loc": [], "path": "$", "msg": "the body must be a JSON object"}])
    errors: list[dict] = []
    for key in sorted(set(body) - set(JobCreate.model_fields)):
        errors.append({"loc": [key], "path": f"$.{key}", "msg": "unknown field (use case_id, case and speeds)"})
    case_id, case, speeds = body.get("case_id"), None, None
    if (case_id is None) == (body.get("case") is None):
        errors.append({"loc": [], "path": "$", "msg": "give exactly one of case_id (a stored case) and case "
                                                      "(a case document)"})
    if case_id is not None and not isinstance(case_id, str):
        errors.append({"loc": ["case_id"], "path": "$.case_id", "msg": "the case id must be a string"})
    if body.get("case") is not None:
        try:
            case = parse_servable_case(body["case"])
        except solver.CaseError as exc:
            errors += _prefixed(exc, "case")
    if body.get("speeds") is not None:
        try:
            speeds = SpeedRange.model_validate(body["speeds"])
        except ValidationError as exc:  # describe it as the solver does
            errors += _prefixed(solver.CaseError(solver.case.describe_errors(exc)), "speeds")
    if errors:
        raise solver.CaseError(errors)
    return case_id, case, speeds


def summary_of(case: solver.Case) -> tuple[dict, solver.Model]:
    """The case's summary and model, built once per process per case."""
    def make() -> tuple[dict, solver.Model]:
        model = solver.build_model(case)
        return solver.case_summary(model), model
    return _summaries.get(canonical_hash(case.model_dump(mode="json")), make)


def job_size(model: solver.Model, summary: dict, speeds: list[float]) -> float:
    """DOF × time steps, summed over the speeds (the steps of each speed include dt_max and the tail)."""
    return float(summary["n_dof"]) * sum(time_grid(model, v).n_total for v in speeds)


def size_problem(size: float, summary: dict, speeds: list[float], settings: Settings) -> str | None:
    if size <= settings.max_job_size:
        return None
    return (f"the job is too large: {summary['n_dof']} DOF × {size / summary['n_dof'] / len(speeds):.0f} time steps "
            f"× {len(speeds)} speeds = {size:.3g}, above the limit of {settings.max_job_size:.3g} "
            f"(TTBI_MAX_JOB_SIZE); run fewer speeds or fewer time steps")


def plan_job(case: solver.Case, speeds: list[float], settings: Settings) -> tuple[dict, float, int, str | None]:
    """``(summary to store, size, trains, problem)`` of a job running ``case`` at ``speeds``.

    A case with several trains stores ``{"per_train": [{"name", "summary"}, ...]}`` (each train's
    :func:`solver.case_summary`, in the order of :func:`train_cases`) and its size is the sum over the
    trains; ``problem`` says why the job is too large, or is None."""
    if not case.several_trains:
        summary, model = summary_of(case)
        size = job_size(model, summary, speeds)
        return summary, size, 1, size_problem(size, summary, speeds, settings)
    parts = [(name, *summary_of(sub)) for name, sub in train_cases(case)]
    size = sum(job_size(model, summary, speeds) for _, summary, model in parts)
    problem = None
    if size > settings.max_job_size:
        problem = (f"the job is too large: {len(parts)} trains × {len(speeds)} speeds, DOF × time steps summed "
                   f"over them = {size:.3g}, above the limit of {settings.max_job_size:.3g} (TTBI_MAX_JOB_SIZE); "
                   f"run fewer trains, fewer speeds or fewer time steps")
    return {"per_train": [{"name": name, "summary": summary} for name, summary, _ in parts]}, size, len(parts), problem


def is_envelope(job: JobRow) -> bool:
    return "per_train" in job.summary


def _envelope_results(case: solver.Case, job: JobRow, rows: list[tuple[int, dict]]) -> dict:
    """The envelope document from the stored (speed index, result) rows, index ``t·S + j`` being train
    ``t`` at speed ``j``.  Unfinished, the envelope is over the speeds that every train has finished
    and ``per_train`` holds each train's finished speeds."""
    n = len(job.speeds)
    subs = train_cases(case)
    groups: list[dict[int, dict]] = [{} for _ in subs]
    for k, result in rows:
        groups[k // n][k % n] = result
    summaries = [p["summary"] for p in job.summary["per_train"]]

    def documents(keep: Callable[[int], bool]) -> list[tuple[str, dict]]:
        return [(name, solver.results_document(sub, summary, [r for j, r in sorted(g.items()) if keep(j)]))
                for (name, sub), summary, g in zip(subs, summaries, groups)]

    whole = documents(lambda j: True)
    if all(len(g) == n for g in groups):
        return envelope_document(case, whole)
    common = set.intersection(*(set(g) for g in groups))
    doc = envelope_document(case, documents(lambda j: j in common))
    doc["per_train"] = dict(whole)
    return doc


def case_of(case_id: str, document: dict) -> solver.Case:
    return _cases.get(case_id, lambda: solver.parse_case(document))


def results_document(job: JobRow, case_document: Callable[[], dict],
                     per_speed: Callable[[], list[tuple[int, dict]]], done: int) -> dict:
    """The results document of a job from its stored (speed index, result) rows; of a job over several
    trains, the envelope (:func:`solver.post.envelope.envelope_document`); a succeeded job's is built once
    and kept (it is final)."""
    def build() -> dict:
        case = case_of(job.case_id, case_document())
        if is_envelope(job):
            return _envelope_results(case, job, per_speed())
        return solver.results_document(case, job.summary, [r for _, r in per_speed()])
    if job.status == SUCCEEDED:
        return _documents.get(job.id, build)
    doc = build()
    doc["partial"] = True
    doc["progress"] = {"done": done, "total": job.total}
    doc["status"] = job.status
    return doc


def results_json(job: JobRow, document: Callable[[], dict]) -> bytes:
    """The document as JSON bytes; a succeeded job's are encoded once."""
    def encode() -> bytes:
        return json.dumps(document(), ensure_ascii=False, allow_nan=False, separators=(",", ":")).encode()
    return _encoded.get(job.id, encode) if job.status == SUCCEEDED else encode()


FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def guard_cell(cell: str) -> str:
    """A text cell that a spreadsheet would read as a formula gets a leading apostrophe; numbers stay."""
    return "'" + cell if cell.startswith(FORMULA_START) and not _is_number(cell) else cell


def safe_csv(text: str) -> str:
    """The CSV with every text cell that could start a formula neutralised (OWASP CSV injection)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    for row in csv.reader(io.StringIO(text)):
        writer.writerow([guard_cell(cell) for cell in row])
    return out.getvalue()
