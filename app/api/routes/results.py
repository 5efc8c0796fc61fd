"""Results of a job: the results document (``ttbi schema results``) as JSON, CSV, xlsx, plots and the
calculation report (PDF)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import Response

import solver
from app import service
from app.api.deps import OwnerDep, SessionDep
from app.api.routes.jobs import job_or_404
from app.core import store
from app.core.db import SUCCEEDED, CaseRow, JobRow
from app.models import ErrorPublic
from solver.post import plots
from solver.post.report import report_pdf
from solver.post.workbook import results_xlsx

router = APIRouter(prefix="/v1/jobs", tags=["results"])

Partial = Annotated[bool, Query(description="While the job runs (or after it failed or was cancelled): "
                                            "the speeds stored so far, instead of 409")]
ERRORS = {404: {"model": ErrorPublic}, 409: {"model": ErrorPublic, "description": "The job is not finished"}}


def _job(session, job_id: str, owner: str | None, partial: bool) -> tuple[JobRow, int]:
    """The job and its stored speed count; 409 unless it succeeded or partial results are asked for."""
    job = job_or_404(session, job_id, owner)
    done = store.progress(session, [job.id])[job.id]
    if job.status != SUCCEEDED and not partial:
        raise HTTPException(409, detail=f"Job {job.status}: results are complete only once it has succeeded "
                                        f"({done} of {job.total} speeds stored); ask with ?partial=true")
    return job, done


def _document(session, job: JobRow, done: int) -> dict:
    return service.results_document(job, lambda: session.get(CaseRow, job.case_id).document,
                                    lambda: store.stored_indexed(session, job.id), done)


def document(session, job_id: str, owner: str | None, partial: bool) -> dict:
    """The results document of the owner's job (404, or 409 while unfinished unless ``partial``)."""
    return _document(session, *_job(session, job_id, owner, partial))


@router.get("/{job_id}/results", responses=ERRORS)
def read_results(job_id: str, session: SessionDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """The results document; ``partial=true`` adds ``partial``, ``status`` and ``progress`` to an unfinished one."""
    job, done = _job(session, job_id, owner, partial)
    return Response(service.results_json(job, lambda: _document(session, job, done)), media_type="application/json")


@router.get("/{job_id}/results.csv", response_class=Response, responses={**ERRORS, 200: {"content": {"text/csv": {}}}})
def read_results_csv(job_id: str, session: SessionDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """One row per speed; text cells never start a formula."""
    text = service.safe_csv(solver.results_csv(document(session, job_id, owner, partial)))
    return Response(text, media_type="text/csv; charset=utf-8",
                    headers={"Content-Disposition": f'attachment; filename="{job_id}.csv"'})


XLSX = "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet"
_reports = service.LRU(16)  # a succeeded job's report is final: rendered once per process


@router.get("/{job_id}/results.xlsx", response_class=Response, responses={**ERRORS, 200: {"content": {XLSX: {}}}})
def read_results_xlsx(job_id: str, session: SessionDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """A summary sheet, the results (of an envelope: with the governing trains) and a sheet per train."""
    return Response(results_xlsx(document(session, job_id, owner, partial)), media_type=XLSX,
                    headers={"Content-Disposition": f'attachment; filename="{job_id}.xlsx"'})


@router.get("/{job_id}/report.pdf", response_class=Response,
            responses={**ERRORS, 200: {"content": {"application/pdf": {}}}})
def read_report(job_id: str, session: SessionDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """The calculation report: inputs, model, code checks, per monitor its peaks and figures, warnings."""
    job, done = _job(session, job_id, owner, partial)

    def render() -> bytes:
        return report_pdf(_document(session, job, done))
    pdf = _reports.get(job.id, render) if job.status == SUCCEEDED else render()
    return Response(pdf, media_type="application/pdf",
                    headers={"Content-Disposition": f'inline; filename="{job_id}.pdf"'})


MEDIA = {"png": "image/png", "svg": "image/svg+xml"}


@router.get("/{job_id}/plots/{name}.{fmt}", response_class=Response,
            responses={**ERRORS, 200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_plot(job_id: str, name: str, fmt: Literal["png", "svg"], session: SessionDep, owner: OwnerDep,
              partial: Partial = False) -> Response:
    """``<monitor>-<quantity>-dmf`` or ``-peak`` against speed, or ``contact-force-peak``."""
    doc = document(session, job_id, owner, partial)
    names = plots.figure_names(doc)
    if name not in names:
        raise HTTPException(404, detail=f"Plot not found; this job has: {', '.join(names)}")
    return Response(plots.render_figure(doc, name, fmt), media_type=MEDIA[fmt])
