"""Results of a job: the document of DESIGN.md section 5 as JSON, CSV and plots (:mod:`app.service.results`)."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from fastapi.responses import Response

from app.api.deps import RESULT_ERRORS, OwnerDep, Partial, ReadDep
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


@router.get("/{job_id}/plots/{name}.{fmt}", response_class=Response,
            responses={**RESULT_ERRORS, 200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_plot(job_id: str, name: str, fmt: Literal["png", "svg"], read: ReadDep, owner: OwnerDep,
              partial: Partial = False) -> Response:
    """``<monitor>-<quantity>-dmf`` or ``-peak`` against speed, or ``contact-force-peak``."""
    return Response(read(results.job_plot, job_id, owner, name, fmt, partial), media_type=MEDIA[fmt])
