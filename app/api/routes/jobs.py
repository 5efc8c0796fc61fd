"""``/v1/jobs``: submit a sweep, follow it, list, cancel."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, HTTPException, Query
from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError

import solver
from app import service
from app.api.deps import JsonBody, OwnerDep, SessionDep, SettingsDep
from app.core import store
from app.core.db import ACTIVE, CANCELLED, JobRow, session_scope
from app.models import ErrorPublic, JobPublic, JobsPublic, Progress
from worker.dispatch import send_blocks

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])

JOB_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"$ref": "#/components/schemas/JobCreate"}}}}}


def job_public(job: JobRow, done: int) -> JobPublic:
    base = f"/v1/jobs/{job.id}"
    return JobPublic(id=job.id, case_id=job.case_id, status=job.status, progress=Progress(done=done, total=job.total),
                     speeds=job.speeds, size=job.size, created_at=job.created_at, started_at=job.started_at,
                     finished_at=job.finished_at, error=job.error,
                     links={"self": base, "results": f"{base}/results", "csv": f"{base}/results.csv",
                            "xlsx": f"{base}/results.xlsx", "report": f"{base}/report.pdf",
                            "case": f"/v1/cases/{job.case_id}"})


def job_or_404(session, job_id: str, owner: str | None) -> JobRow:
    job = store.get_owned(session, JobRow, job_id, owner)
    if job is None:
        raise HTTPException(404, detail="Job not found")
    return job


def _accepted(job: JobRow, done: int, status_code: int = 202) -> JSONResponse:
    return JSONResponse(job_public(job, done).model_dump(mode="json"), status_code=status_code,
                        headers={"Location": f"/v1/jobs/{job.id}"})


def _replay(job: JobRow, request_hash: str, settings) -> JSONResponse:
    if job.request_hash != request_hash:
        raise HTTPException(422, detail="This Idempotency-Key was used with a different request")
    with session_scope(settings) as session:
        done = store.progress(session, [job.id])[job.id]
    return _accepted(job, done)


@router.post("", status_code=202, response_model=JobPublic, openapi_extra=JOB_BODY,
             responses={422: {"model": ErrorPublic}, 404: {"model": ErrorPublic}, 429: {"model": ErrorPublic}})
def create_job(body: JsonBody, settings: SettingsDep, owner: OwnerDep,
               idempotency_key: Annotated[str | None, Header(max_length=200)] = None) -> JSONResponse:
    """Queue a sweep of a stored case (``case_id``) or of a case given here (``case``).

    The job and its blocks are committed before any block is sent; with the
    broker down the job is still accepted (``queued``) and sent when it is back.
    A repeated ``Idempotency-Key`` returns the job it created.
    """
    case_id, case, speeds = service.read_job_request(body)
    request_hash = service.canonical_hash(body)
    with session_scope(settings) as session:
        if idempotency_key and (job := store.by_idempotency_key(session, JobRow, owner, idempotency_key)):
            return _replay(job, request_hash, settings)
        if case_id is not None:
            row = store.get_case(session, case_id, owner)
            if row is None:
                raise HTTPException(404, detail="Case not found")
            case = service.case_of(row.id, row.document)
        if owner is not None and store.count_active_jobs(session, owner) >= settings.max_active_jobs_per_token:
            raise HTTPException(429, detail=f"Too many active jobs: at most {settings.max_active_jobs_per_token} "
                                            f"queued or running per token")
    speed_list = speeds.values() if speeds is not None else case.analysis.speeds.values()
    summary, size, trains, problem = service.plan_job(case, speed_list, settings)
    if problem:
        raise solver.CaseError([{"loc": ["speeds"] if speeds else [], "path": "$.speeds" if speeds else "$",
                                 "msg": problem}])
    try:
        with session_scope(settings, write=True) as session:
            row = store.get_case(session, case_id, owner) if case_id else store.add_case(
                session, case.model_dump(mode="json"), owner)
            job = store.add_job(session, row, speed_list, summary, size, settings.block_size, owner,
                                idempotency_key, request_hash, trains)
            blocks = store.unsent_blocks(session, job.id)
    except IntegrityError:  # the same Idempotency-Key raced in: answer with the job that won
        with session_scope(settings) as session:
            job = store.by_idempotency_key(session, JobRow, owner, idempotency_key)
        if job is None:
            raise
        return _replay(job, request_hash, settings)
    send_blocks(settings, blocks)  # after the commit; a broker that is down leaves them to the reaper
    return _accepted(job, 0)


@router.get("", response_model=JobsPublic)
def list_jobs(session: SessionDep, owner: OwnerDep, limit: Annotated[int, Query(ge=1, le=100)] = 20,
              offset: Annotated[int, Query(ge=0)] = 0) -> JobsPublic:
    """The caller's jobs, newest first."""
    rows, count = store.list_jobs(session, owner, limit, offset)
    done = store.progress(session, [j.id for j in rows])
    return JobsPublic(data=[job_public(j, done[j.id]) for j in rows], count=count, limit=limit, offset=offset)


@router.get("/{job_id}", response_model=JobPublic, responses={404: {"model": ErrorPublic}})
def read_job(job_id: str, session: SessionDep, owner: OwnerDep) -> JobPublic:
    job = job_or_404(session, job_id, owner)
    return job_public(job, store.progress(session, [job.id])[job.id])


@router.delete("/{job_id}", status_code=202, response_model=JobPublic,
               responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def cancel_job(job_id: str, settings: SettingsDep, owner: OwnerDep) -> JSONResponse:
    """Cancel a queued or running job: its pending blocks are dropped and running ones stop at the next speed."""
    with session_scope(settings, write=True) as session:
        job = job_or_404(session, job_id, owner)
        if job.status in ACTIVE:
            store.set_status(session, job.id, CANCELLED, "cancelled by request")
        elif job.status != CANCELLED:
            raise HTTPException(409, detail=f"Job already {job.status}")
        session.refresh(job)
        done = store.progress(session, [job.id])[job.id]
    return _accepted(job, done)
