"""Results of a job: the results document (``ttbi schema results``) as JSON, CSV, xlsx and plots, and the
calculation report (PDF) (:mod:`app.service.results`)."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from fastapi.responses import Response

from app.api.deps import RESULT_ERRORS, OwnerDep, Partial, ReadDep, UnitsQuery
from app.service import results
from app.service.figures import MEDIA

router = APIRouter(prefix="/v1/jobs", tags=["results"])


@router.get("/{job_id}/results", responses=RESULT_ERRORS)
def read_results(job_id: str, read: ReadDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """The results document; ``partial=true`` adds ``partial``, ``status`` and ``progress`` to an unfinished one."""
    return Response(read(results.results_json, job_id, owner, partial), media_type="application/json")


@router.get("/{job_id}/results.csv", response_class=Response,
            responses={**RESULT_ERRORS, 200: {"content": {"text/csv": {}}}})
def read_results_csv(job_id: str, read: ReadDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """One row per speed; text cells never start a formula."""
    return Response(read(results.results_csv, job_id, owner, partial), media_type="text/csv; charset=utf-8",
                    headers={"Content-Disposition": f'attachment; filename="{job_id}.csv"'})


XLSX = "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet"


@router.get("/{job_id}/results.xlsx", response_class=Response,
            responses={**RESULT_ERRORS, 200: {"content": {XLSX: {}}}})
def read_results_xlsx(job_id: str, read: ReadDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """A summary sheet, the results (of an envelope: with the governing trains) and a sheet per train."""
    return Response(read(results.results_workbook, job_id, owner, partial), media_type=XLSX,
                    headers={"Content-Disposition": f'attachment; filename="{job_id}.xlsx"'})


@router.get("/{job_id}/report.pdf", response_class=Response,
            responses={**RESULT_ERRORS, 200: {"content": {"application/pdf": {}}}})
def read_report(job_id: str, read: ReadDep, owner: OwnerDep, partial: Partial = False) -> Response:
    """The calculation report: inputs, model, code checks, per monitor its peaks and figures, warnings."""
    return Response(read(results.job_report, job_id, owner, partial), media_type="application/pdf",
                    headers={"Content-Disposition": f'inline; filename="{job_id}.pdf"'})


@router.get("/{job_id}/plots", responses=RESULT_ERRORS)
def list_plots(job_id: str, read: ReadDep, owner: OwnerDep, partial: Partial = False) -> dict:
    """The plots of the job's results, in the order the dashboard shows them: ``<monitor>-<quantity>-dmf``
    where the monitor has a DMF of that quantity, ``<monitor>-<quantity>-peak`` for every quantity of every
    monitor, and ``contact-force-peak``."""
    return read(results.job_plots, job_id, owner, partial)


@router.get("/{job_id}/plots/{name}.{fmt}", response_class=Response,
            responses={**RESULT_ERRORS, 200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_plot(job_id: str, name: str, fmt: Literal["png", "svg"], read: ReadDep, owner: OwnerDep,
              partial: Partial = False, units: UnitsQuery = "si") -> Response:
    """``<monitor>-<quantity>-dmf`` or ``-peak`` against speed, or ``contact-force-peak``."""
    return Response(read(results.job_plot, job_id, owner, name, fmt, partial, units), media_type=MEDIA[fmt])
