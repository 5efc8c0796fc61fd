"""Results of jobs: the results document (:func:`solver.results_document`) from the stored speeds, as JSON,
CSV and xlsx, the calculation report (PDF), and the figures of one job or of several compared.

A job over several trains (an envelope) has the envelope of its trains' documents
(:func:`solver.post.envelope.envelope_document`).  A succeeded job's document and its JSON are built once per
process and kept: they are final, so they never go stale.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable

from sqlalchemy.orm import Session

import solver
from app import display
from app.core import cache, store
from app.core.db import SUCCEEDED, CaseRow, JobRow
from app.service import figures
from app.service.errors import Refused
from app.service.jobs import job_or_404
from solver.case import train_cases
from solver.post import plots
from solver.post.convergence import convergence_block, convergence_warnings
from solver.post.envelope import envelope_document
from solver.post.report import report_pdf
from solver.post.workbook import results_xlsx

_documents, _encoded, _reports = cache.LRU(64), cache.LRU(64), cache.LRU(16)


def is_envelope(job: JobRow) -> bool:
    return "per_train" in job.summary


def _envelope_document(case: solver.Case, job: JobRow, stored: list[dict[int, dict]]) -> dict:
    """The envelope document from each train's stored results (by speed position).  Unfinished, the envelope
    is over the speeds that every train has finished and ``per_train`` holds each train's finished speeds."""
    subs = train_cases(case)
    summaries = [p["summary"] for p in job.summary["per_train"]]

    def documents(keep: Callable[[int], bool]) -> list[tuple[str, dict]]:
        return [(name, solver.results_document(sub, summary, [r for j, r in sorted(g.items()) if keep(j)]))
                for (name, sub), summary, g in zip(subs, summaries, stored)]

    whole = documents(lambda j: True)
    if all(len(g) == len(job.speeds) for g in stored):
        return envelope_document(case, whole)
    common = set.intersection(*(set(g) for g in stored))
    doc = envelope_document(case, documents(lambda j: j in common))
    doc["per_train"] = dict(whole)
    return doc


def _build(session: Session, job: JobRow) -> dict:
    case = cache.stored_case(job.case_id, lambda: session.get(CaseRow, job.case_id).document)
    stored = store.stored_by_train(session, job)
    if is_envelope(job):
        doc = _envelope_document(case, job, stored)
    else:
        doc = solver.results_document(case, job.summary, [r for _, r in sorted(stored[0].items())])
    if (job.summary.get(store.CONVERGENCE) or {}).get("runs") is not None:
        _add_convergence(doc, case, job, stored, store.stored_refined(session, job))
    return doc


def _add_convergence(doc: dict, case: solver.Case, job: JobRow, stored: list[dict[int, dict]],
                     refined: dict[str, dict[tuple[int, int], dict]]) -> None:
    """The convergence block of the job's stored sweep and convergence solves (those stored so far: a change
    not yet solved is null), and its warnings."""
    by_run = {(t, j): r for t, results in enumerate(stored) for j, r in results.items()}
    block = convergence_block(case, job.speeds, by_run, refined)
    doc["convergence"] = block
    doc["warnings"] = doc["warnings"] + convergence_warnings(block)


def _finished(session: Session, job_id: str, owner: str | None, partial: bool) -> tuple[JobRow, int]:
    """The owner's job and its stored speed count; 409 unless it succeeded or partial results are asked for."""
    job = job_or_404(session, job_id, owner)
    done = store.progress(session, [job.id])[job.id]
    if job.status != SUCCEEDED and not partial:
        raise Refused(409, f"Job {job.status}: results are complete only once it has succeeded "
                           f"({done} of {job.total} speeds stored); ask with ?partial=true")
    return job, done


def _document(session: Session, job: JobRow, done: int) -> dict:
    if job.status == SUCCEEDED:
        return _documents.get(job.id, lambda: _build(session, job))
    doc = _build(session, job)
    doc["partial"] = True
    doc["progress"] = {"done": done, "total": job.total}
    doc["status"] = job.status
    return doc


def document(session: Session, job_id: str, owner: str | None, partial: bool) -> dict:
    """The results document of the owner's job (404; 409 while unfinished unless ``partial``, which adds
    ``partial``, ``status`` and ``progress`` to an unfinished one)."""
    return _document(session, *_finished(session, job_id, owner, partial))


def results_json(session: Session, job_id: str, owner: str | None, partial: bool) -> bytes:
    """:func:`document` as JSON bytes; a succeeded job's are encoded once."""
    job, done = _finished(session, job_id, owner, partial)

    def encode() -> bytes:
        return json.dumps(_document(session, job, done), ensure_ascii=False, allow_nan=False,
                          separators=(",", ":")).encode()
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


def results_csv(session: Session, job_id: str, owner: str | None, partial: bool) -> str:
    """One row per speed (:func:`solver.results_csv`); text cells never start a formula."""
    return safe_csv(solver.results_csv(document(session, job_id, owner, partial)))


def results_workbook(session: Session, job_id: str, owner: str | None, partial: bool) -> bytes:
    """The results as xlsx (:func:`solver.post.workbook.results_xlsx`): a summary, the results, a sheet per
    train."""
    return results_xlsx(document(session, job_id, owner, partial))


def job_report(session: Session, job_id: str, owner: str | None, partial: bool) -> bytes:
    """The calculation report (:func:`solver.post.report.report_pdf`); a succeeded job's is rendered once."""
    job, done = _finished(session, job_id, owner, partial)

    def render() -> bytes:
        return report_pdf(_document(session, job, done))
    return _reports.get(job.id, render) if job.status == SUCCEEDED else render()


#: The plots of no monitor, by the quantity they show.
OTHER_PLOTS = {plots.CONTACT_FIGURE: "contact", plots.SAFETY_FIGURE: "running_safety"}


def _plot_entry(base: str, name: str) -> dict:
    monitor, quantity, kind = (None, OTHER_PLOTS[name], "peak") if name in OTHER_PLOTS else name.rsplit("-", 2)
    return {"name": name, "monitor": monitor, "quantity": quantity, "kind": kind,
            "png": f"{base}/{name}.png", "svg": f"{base}/{name}.svg"}


def job_plots(session: Session, job_id: str, owner: str | None, partial: bool) -> dict:
    """The plots of the job's results (:func:`solver.post.plots.figure_names`, in that order), each with its
    monitor, quantity and kind (``dmf`` or ``peak``) and where to get it."""
    names = plots.figure_names(document(session, job_id, owner, partial))
    return {"data": [_plot_entry(f"/v1/jobs/{job_id}/plots", name) for name in names], "count": len(names)}


def job_plot(session: Session, job_id: str, owner: str | None, name: str, fmt: str, partial: bool,
             units: display.Units = "si") -> bytes:
    """The figure ``name`` of the job's results (:func:`solver.post.plots.figure_names`) in ``units``."""
    doc = display.in_units(document(session, job_id, owner, partial), units)
    names = plots.figure_names(doc)
    if name not in names:
        raise Refused(404, f"Plot not found; this job has: {', '.join(names)}")
    return figures.render(lambda: plots.draw_figure(doc, name), fmt, units)


def labels_of(documents: list[dict], job_ids: list[str]) -> list[str]:
    """The case names, with the job id where two compared jobs have the same case name."""
    names = [d.get("case_name") or "case" for d in documents]
    return [f"{n} (job {j[:8]})" if names.count(n) > 1 else n for n, j in zip(names, job_ids)]


def compare_plot(session: Session, owner: str | None, job_ids: list[str], monitor: str, quantity: str, stat: str,
                 fmt: str, units: display.Units = "si") -> bytes:
    """``monitor``'s ``quantity.stat`` against speed for the jobs that have it (the speeds stored so far of
    unfinished jobs), the legend naming each case; a CaseError when none has it."""
    documents = [display.in_units(document(session, j, owner, partial=True), units) for j in job_ids]
    blocks = [d["monitors"].get(monitor, {}).get(quantity) for d in documents]
    kept = [(d, j) for d, j, block in zip(documents, job_ids, blocks) if isinstance(block, dict) and stat in block]
    if not kept:
        raise solver.CaseError([{"loc": ["query", "monitor"], "path": "$.query.monitor",
                                 "msg": f"none of these jobs has {quantity}.{stat} at a monitor {monitor!r}"}])
    docs, ids = [d for d, _ in kept], [j for _, j in kept]
    return figures.render(lambda: plots.plot_compare(docs, monitor, quantity, stat, labels=labels_of(docs, ids)),
                          fmt, units)
