"""``/v1/studies``: parametric studies — one job per variant of a base case, followed as one study,
compared as JSON and as overlay plots (the paper's Examples 1–3 are each one study).

The study document is described in :mod:`app.core.studies`.  Every variant is
validated (and sized) before anything is stored; then each variant's job is
created by the jobs route itself (:func:`app.api.routes.jobs.create_job`) and
the study is stored with its links.
"""

from __future__ import annotations

import json
from datetime import datetime
from typing import Annotated, Literal

from fastapi import APIRouter, Header, HTTPException, Query
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field
from sqlalchemy.exc import IntegrityError

import solver
from app import display, service
from app.api.deps import JsonBody, OwnerDep, SessionDep, SettingsDep
from app.api.routes.jobs import create_job, job_public
from app.api.routes.results import MEDIA, Partial, UnitsQuery, document
from app.core import store, studies
from app.core.db import ACTIVE, CANCELLED, FAILED, QUEUED, RUNNING, SUCCEEDED, StudyRow, session_scope
from app.models import ErrorPublic, JobPublic, JobStatus, Progress

router = APIRouter(prefix="/v1/studies", tags=["studies"])


class VariantPublic(BaseModel):
    index: int = Field(description="The variation's index in the study")
    label: str
    job: JobPublic


class StudyPublic(BaseModel):
    id: str
    name: str
    status: JobStatus = Field(description="failed or cancelled if a job is; succeeded when all are; running once "
                                          "one has started; else queued")
    progress: Progress = Field(description="Speeds stored and speeds in all, over the variants")
    created_at: datetime
    variants: list[VariantPublic]
    links: dict[str, str]


class StudiesPublic(BaseModel):
    data: list[StudyPublic]
    count: int
    limit: int
    offset: int


class ExampleStudyPublic(BaseModel):
    id: str = Field(description="File name without .json")
    name: str
    description: str | None = None
    study: dict = Field(description="The study document, ready to POST")


class ExampleStudiesPublic(BaseModel):
    data: list[ExampleStudyPublic]
    count: int


def aggregate(statuses: list[str]) -> str:
    for status in (FAILED, CANCELLED):
        if status in statuses:
            return status
    if all(s == SUCCEEDED for s in statuses):
        return SUCCEEDED
    return QUEUED if all(s == QUEUED for s in statuses) else RUNNING


def study_public(study: StudyRow, pairs: list, done: dict[str, int]) -> StudyPublic:
    base = f"/v1/studies/{study.id}"
    variants = [VariantPublic(index=link.index, label=link.label, job=job_public(job, done[job.id]))
                for link, job in pairs]
    return StudyPublic(id=study.id, name=study.name, status=aggregate([job.status for _, job in pairs]),
                       progress=Progress(done=sum(done[j.id] for _, j in pairs), total=sum(j.total for _, j in pairs)),
                       created_at=study.created_at, variants=variants,
                       links={"self": base, "comparison": f"{base}/comparison"})


def _public(session, study: StudyRow) -> StudyPublic:
    pairs = store.study_jobs(session, [study.id])[study.id]
    return study_public(study, pairs, store.progress(session, [j.id for _, j in pairs]))


def study_or_404(session, study_id: str, owner: str | None) -> StudyRow:
    study = store.get_owned(session, StudyRow, study_id, owner)
    if study is None:
        raise HTTPException(404, detail="Study not found")
    return study


@router.get("/examples", response_model=ExampleStudiesPublic)
def list_example_studies(_owner: OwnerDep) -> ExampleStudiesPublic:
    """The shipped example studies (``examples/studies/*.json``): the paper's Examples 1–3."""
    data = [ExampleStudyPublic(id=i, name=s.get("name", i), description=s.get("description"), study=s)
            for i, s in studies.example_studies()]
    return ExampleStudiesPublic(data=data, count=len(data))


@router.post("", status_code=202, response_model=StudyPublic,
             responses={422: {"model": ErrorPublic}, 404: {"model": ErrorPublic}, 429: {"model": ErrorPublic}})
def create_study(body: JsonBody, settings: SettingsDep, owner: OwnerDep,
                 idempotency_key: Annotated[str | None, Header(max_length=200)] = None) -> JSONResponse:
    """Queue one job per variation of the base case (``base``, ``base_case_id`` or ``base_example``).

    Every variant is validated as a whole case first; a 422 names each bad
    variation (``$.variations[i]...``) and nothing is stored.  A repeated
    ``Idempotency-Key`` returns the study it created (422 with another body).
    """
    request_hash = service.canonical_hash(body)
    if idempotency_key and (replayed := _replay(settings, owner, idempotency_key, request_hash)):
        return replayed

    def stored_case(case_id: str) -> dict | None:
        with session_scope(settings) as session:
            row = store.get_case(session, case_id, owner)
            return row.document if row is not None else None

    document, variants = studies.expand(body, stored_case)
    errors = []
    for v in variants:
        summary, model = service.summary_of(v["case"])
        speeds = v["case"].analysis.speeds.values()
        if problem := service.size_problem(service.job_size(model, summary, speeds), summary, speeds, settings):
            errors.append({"loc": ["variations", v["index"]], "path": f"$.variations[{v['index']}]",
                           "msg": f"variant {v['index']} ({v['label']}): {problem}"})
    if errors:
        raise solver.CaseError(errors)
    if owner is not None:
        with session_scope(settings) as session:
            active = store.count_active_jobs(session, owner)
        if active + len(variants) > settings.max_active_jobs_per_token:
            raise HTTPException(429, detail=f"Too many active jobs: this study needs {len(variants)}, {active} are "
                                            f"queued or running, at most {settings.max_active_jobs_per_token} per token")
    links = []
    try:
        for v in variants:
            response = create_job({"case": v["document"]}, settings, owner, None)
            links.append((v["index"], v["label"], json.loads(response.body)["id"]))
    except Exception:  # e.g. another POST took the last active-job slots meanwhile: stop what was started
        _cancel(settings, [job_id for _, _, job_id in links], "its study could not be created")
        raise
    try:
        with session_scope(settings, write=True) as session:
            study = store.add_study(session, document, owner, links, idempotency_key, request_hash)
    except IntegrityError:  # the same Idempotency-Key raced in: its jobs are not needed, answer with the winner
        _cancel(settings, [job_id for _, _, job_id in links], "the same Idempotency-Key created another study")
        if (replayed := _replay(settings, owner, idempotency_key, request_hash)) is None:
            raise
        return replayed
    return _accepted(settings, study.id)


def _accepted(settings, study_id: str) -> JSONResponse:
    with session_scope(settings) as session:
        public = _public(session, session.get(StudyRow, study_id))
    return JSONResponse(public.model_dump(mode="json"), status_code=202, headers={"Location": f"/v1/studies/{study_id}"})


def _replay(settings, owner: str | None, key: str, request_hash: str) -> JSONResponse | None:
    with session_scope(settings) as session:
        study = store.by_idempotency_key(session, StudyRow, owner, key)
    if study is None:
        return None
    if study.request_hash != request_hash:
        raise HTTPException(422, detail="This Idempotency-Key was used with a different request")
    return _accepted(settings, study.id)


def _cancel(settings, job_ids: list[str], reason: str) -> None:
    with session_scope(settings, write=True) as session:
        for job_id in job_ids:
            store.set_status(session, job_id, CANCELLED, reason)


@router.get("", response_model=StudiesPublic)
def list_studies(session: SessionDep, owner: OwnerDep, limit: Annotated[int, Query(ge=1, le=100)] = 20,
                 offset: Annotated[int, Query(ge=0)] = 0) -> StudiesPublic:
    """The caller's studies, newest first."""
    rows, count = store.list_studies(session, owner, limit, offset)
    pairs = store.study_jobs(session, [s.id for s in rows])
    done = store.progress(session, [j.id for p in pairs.values() for _, j in p])
    return StudiesPublic(data=[study_public(s, pairs[s.id], done) for s in rows], count=count, limit=limit,
                         offset=offset)


@router.get("/{study_id}", response_model=StudyPublic, responses={404: {"model": ErrorPublic}})
def read_study(study_id: str, session: SessionDep, owner: OwnerDep) -> StudyPublic:
    return _public(session, study_or_404(session, study_id, owner))


@router.delete("/{study_id}", status_code=202, response_model=StudyPublic, responses={404: {"model": ErrorPublic}})
def cancel_study(study_id: str, settings: SettingsDep, owner: OwnerDep) -> StudyPublic:
    """Cancel every queued or running job of the study (finished ones stay as they are)."""
    with session_scope(settings, write=True) as session:
        study = study_or_404(session, study_id, owner)
        for _, job in store.study_jobs(session, [study.id])[study.id]:
            if job.status in ACTIVE:
                store.set_status(session, job.id, CANCELLED, "cancelled with its study")
    with session_scope(settings) as session:
        return _public(session, study_or_404(session, study_id, owner))


def _documents(session, study_id: str, owner: str | None, partial: bool) -> tuple[StudyRow, list, list[dict]]:
    study = study_or_404(session, study_id, owner)
    pairs = store.study_jobs(session, [study.id])[study.id]
    status = aggregate([job.status for _, job in pairs])
    if status != SUCCEEDED and not partial:
        raise HTTPException(409, detail=f"Study {status}: the comparison is complete only once every variant's job "
                                        f"has succeeded; ask with ?partial=true")
    return study, pairs, [document(session, job.id, owner, partial=True) for _, job in pairs]


@router.get("/{study_id}/comparison", responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def read_comparison(study_id: str, session: SessionDep, owner: OwnerDep, partial: Partial = False) -> dict:
    """Per variant (in the study's order) its label, job and results document, and the overlay figures
    (``plots/<name>.png|svg``) every variant can draw."""
    study, pairs, docs = _documents(session, study_id, owner, partial)
    base = f"/v1/studies/{study.id}/plots"
    return {"study_id": study.id, "name": study.name, "status": aggregate([j.status for _, j in pairs]),
            "labels": [link.label for link, _ in pairs],
            "variants": [{"index": link.index, "label": link.label, "job_id": job.id, "status": job.status,
                          "results": doc} for (link, job), doc in zip(pairs, docs)],
            "figures": [{**spec, "png": f"{base}/{spec['name']}.png", "svg": f"{base}/{spec['name']}.svg"}
                        for spec in studies.figure_specs(docs)]}


@router.get("/{study_id}/plots/{name}.{fmt}", response_class=Response,
            responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic},
                       200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_overlay(study_id: str, name: str, fmt: Literal["png", "svg"], session: SessionDep, owner: OwnerDep,
                 partial: Partial = False, units: UnitsQuery = "si") -> Response:
    """``<monitor>-<quantity>-<stat>`` against speed, one line per variant, the legend naming each
    (stat: dmf, dmf_min, max, min or max_abs)."""
    study, pairs, docs = _documents(session, study_id, owner, partial)
    try:
        ax = studies.draw_overlay([display.in_units(d, units) for d in docs], [link.label for link, _ in pairs], name)
    except KeyError:
        names = ", ".join(s["name"] for s in studies.figure_specs(docs))
        raise HTTPException(404, detail=f"Plot not found; this study has, e.g.: {names}") from None
    return Response(display.figure_bytes(ax, fmt, units), media_type=MEDIA[fmt],
                    headers={"Content-Disposition": f'inline; filename="study-{study.id[:8]}-{name}.{fmt}"'})
