"""``/v1/jobs``: submit a sweep, follow it, list, cancel (the work: :mod:`app.service.jobs`)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Query
from fastapi.responses import JSONResponse

from app.api.deps import JobRequest, JsonBody, Offset, OwnerDep, ReadDep, SettingsDep
from app.core.cache import canonical_hash
from app.core.db import JobRow
from app.models import ErrorPublic, JobPublic, JobsPublic
from app.service import jobs

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])

JOB_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"$ref": "#/components/schemas/JobCreate"}}}}}


def _accepted(job: JobRow, done: int) -> JSONResponse:
    return JSONResponse(jobs.job_public(job, done).model_dump(mode="json"), status_code=202,
                        headers={"Location": f"/v1/jobs/{job.id}"})


@router.post("", status_code=202, response_model=JobPublic, openapi_extra=JOB_BODY,
             responses={422: {"model": ErrorPublic}, 404: {"model": ErrorPublic}, 429: {"model": ErrorPublic}})
def create_job(request: JobRequest, body: JsonBody, settings: SettingsDep, owner: OwnerDep,
               idempotency_key: Annotated[str | None, Header(max_length=200)] = None) -> JSONResponse:
    """Queue a sweep of a stored case (``case_id``) or of a case given here (``case``).

    The job and its blocks are committed before any block is sent; with the
    broker down the job is still accepted (``queued``) and sent when it is back.
    A repeated ``Idempotency-Key`` returns the job it created.
    """
    return _accepted(*jobs.create_job(request, settings, owner, idempotency_key, canonical_hash(body)))


@router.get("", response_model=JobsPublic)
def list_jobs(read: ReadDep, owner: OwnerDep, limit: Annotated[int, Query(ge=1, le=100)] = 20,
              offset: Offset = 0) -> JobsPublic:
    """The caller's jobs, newest first."""
    return read(jobs.jobs_page, owner, limit, offset)


@router.get("/{job_id}", response_model=JobPublic, responses={404: {"model": ErrorPublic}})
def read_job(job_id: str, read: ReadDep, owner: OwnerDep) -> JobPublic:
    return read(jobs.read_job, job_id, owner)


@router.delete("/{job_id}", status_code=202, response_model=JobPublic,
               responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def cancel_job(job_id: str, settings: SettingsDep, owner: OwnerDep) -> JSONResponse:
    """Cancel a queued or running job: its pending blocks are dropped and running ones stop at the next speed."""
    return _accepted(*jobs.cancel_job(settings, job_id, owner))
