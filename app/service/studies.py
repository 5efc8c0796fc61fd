"""Parametric studies in the service: one job per variant of a base case, followed as one study, compared
as JSON and as overlay plots (the paper's Examples 1–3 are each one study).

The study document and its expansion into variants are the solver's (:mod:`solver.study`); here the base
may also be a stored case (``base_case_id``).  Every variant is sized before anything is stored (a 422
names each one too large); then each variant runs as an ordinary job (:func:`app.service.jobs.submit`) and
the study is stored with its links.
"""

from __future__ import annotations

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

import solver
import solver.study
from app import display
from app.core import cache, store
from app.core.config import Settings
from app.core.db import (
    ACTIVE,
    CANCELLED,
    FAILED,
    QUEUED,
    RUNNING,
    SUCCEEDED,
    JobRow,
    StudyJobRow,
    StudyRow,
    session_scope,
)
from app.models import ExampleStudiesPublic, ExampleStudyPublic, Progress, StudiesPublic, StudyPublic, VariantPublic
from app.service import figures, jobs, results
from app.service.errors import Refused


def aggregate(statuses: list[str]) -> str:
    """The study's status from its jobs': failed or cancelled if one is; succeeded when all are; queued
    while all are; else running."""
    for status in (FAILED, CANCELLED):
        if status in statuses:
            return status
    if all(s == SUCCEEDED for s in statuses):
        return SUCCEEDED
    return QUEUED if all(s == QUEUED for s in statuses) else RUNNING


def study_public(study: StudyRow, pairs: list[tuple[StudyJobRow, JobRow]], done: dict[str, int]) -> StudyPublic:
    base = f"/v1/studies/{study.id}"
    variants = [VariantPublic(index=link.index, label=link.label, job=jobs.job_public(job, done[job.id]))
                for link, job in pairs]
    return StudyPublic(id=study.id, name=study.name, status=aggregate([job.status for _, job in pairs]),
                       progress=Progress(done=sum(done[j.id] for _, j in pairs), total=sum(j.total for _, j in pairs)),
                       created_at=study.created_at, variants=variants,
                       links={"self": base, "comparison": f"{base}/comparison"})


def _public(session: Session, study: StudyRow) -> StudyPublic:
    pairs = store.study_jobs(session, [study.id])[study.id]
    return study_public(study, pairs, store.progress(session, [j.id for _, j in pairs]))


def study_or_404(session: Session, study_id: str, owner: str | None) -> StudyRow:
    study = store.get_owned(session, StudyRow, study_id, owner)
    if study is None:
        raise Refused(404, "Study not found")
    return study


def example_studies() -> ExampleStudiesPublic:
    """The shipped example studies (``examples/studies/*.json``)."""
    data = [ExampleStudyPublic(id=i, name=s.get("name", i), description=s.get("description"), study=s)
            for i, s in solver.study.example_studies()]
    return ExampleStudiesPublic(data=data, count=len(data))


def _plans(variants: list[solver.study.Variant], settings: Settings) -> list[jobs.Plan]:
    """Each variant's job planned; a CaseError naming every variant that is too large."""
    sized, errors = [], []
    for v in variants:
        speeds = v["case"].analysis.speeds.values()
        sizes, problem = jobs.check_size(v["case"], speeds, settings)
        sized.append((v["case"], speeds, sizes))
        if problem:
            errors.append({"loc": ["variations", v["index"]], "path": f"$.variations[{v['index']}]",
                           "msg": f"variant {v['index']} ({v['label']}): {problem.msg}"})
    if errors:
        raise solver.CaseError(errors)
    return [jobs.plan(*s) for s in sized]


def _study(settings: Settings, study_id: str) -> StudyPublic:
    with session_scope(settings) as session:
        return _public(session, session.get(StudyRow, study_id))


def _replay(settings: Settings, owner: str | None, key: str, request_hash: str) -> StudyPublic | None:
    with session_scope(settings) as session:
        study = store.by_idempotency_key(session, StudyRow, owner, key)
    if study is None:
        return None
    if study.request_hash != request_hash:
        raise Refused(422, "This Idempotency-Key was used with a different request")
    return _study(settings, study.id)


def create_study(body: object, settings: Settings, owner: str | None, idempotency_key: str | None) -> StudyPublic:
    """``POST /v1/studies``: queue one job per variation of the base case; the study created, or the one
    this ``idempotency_key`` created (422 if that was another request).

    Raises
    ------
    solver.CaseError
        With every problem of the study and of its variants, or the variants that are too large.
    Refused
        429 when the owner's active jobs and the study's would be more than ``TTBI_MAX_ACTIVE_JOBS_PER_TOKEN``.
    """
    request_hash = cache.canonical_hash(body)
    if idempotency_key and (replayed := _replay(settings, owner, idempotency_key, request_hash)):
        return replayed

    def stored_case(case_id: str) -> dict | None:
        with session_scope(settings) as session:
            row = store.get_case(session, case_id, owner)
            return row.document if row is not None else None

    document, variants = solver.study.expand(body, stored_case)
    plans = _plans(variants, settings)
    if owner is not None:
        with session_scope(settings) as session:
            active = store.count_active_jobs(session, owner)
        if active + len(variants) > settings.max_active_jobs_per_token:
            raise Refused(429, f"Too many active jobs: this study needs {len(variants)}, {active} are queued or "
                               f"running, at most {settings.max_active_jobs_per_token} per token")
    job_ids: list[str] = []
    try:
        for planned in plans:
            job_ids.append(jobs.submit(settings, owner, planned).id)
    except Exception:  # e.g. another POST took the last active-job slots meanwhile: stop what was started
        jobs.cancel_jobs(settings, job_ids, "its study could not be created")
        raise
    links = [(v["index"], v["label"], job_id) for v, job_id in zip(variants, job_ids)]
    try:
        with session_scope(settings, write=True) as session:
            study = store.add_study(session, document, owner, links, idempotency_key, request_hash)
    except IntegrityError:  # the same Idempotency-Key raced in: its jobs are not needed, answer with the winner
        jobs.cancel_jobs(settings, job_ids, "the same Idempotency-Key created another study")
        if (replayed := _replay(settings, owner, idempotency_key, request_hash)) is None:
            raise
        return replayed
    return _study(settings, study.id)


def studies_page(session: Session, owner: str | None, limit: int, offset: int) -> StudiesPublic:
    """A page of the owner's studies, newest first."""
    rows, count = store.list_studies(session, owner, limit, offset)
    pairs = store.study_jobs(session, [s.id for s in rows])
    done = store.progress(session, [j.id for p in pairs.values() for _, j in p])
    return StudiesPublic(data=[study_public(s, pairs[s.id], done) for s in rows], count=count, limit=limit,
                         offset=offset)


def read_study(session: Session, study_id: str, owner: str | None) -> StudyPublic:
    return _public(session, study_or_404(session, study_id, owner))


def cancel_study(settings: Settings, study_id: str, owner: str | None) -> StudyPublic:
    """Cancel every queued or running job of the study (finished ones stay as they are)."""
    with session_scope(settings, write=True) as session:
        study = study_or_404(session, study_id, owner)
        for _, job in store.study_jobs(session, [study.id])[study.id]:
            if job.status in ACTIVE:
                store.set_status(session, job.id, CANCELLED, "cancelled with its study")
    with session_scope(settings) as session:
        return read_study(session, study_id, owner)


def _documents(session: Session, study_id: str, owner: str | None,
               partial: bool) -> tuple[StudyRow, list[tuple[StudyJobRow, JobRow]], list[dict]]:
    study = study_or_404(session, study_id, owner)
    pairs = store.study_jobs(session, [study.id])[study.id]
    status = aggregate([job.status for _, job in pairs])
    if status != SUCCEEDED and not partial:
        raise Refused(409, f"Study {status}: the comparison is complete only once every variant's job has "
                           f"succeeded; ask with ?partial=true")
    return study, pairs, [results.document(session, job.id, owner, partial=True) for _, job in pairs]


def comparison(session: Session, study_id: str, owner: str | None, partial: bool) -> dict:
    """Per variant (in the study's order) its label, job and results document, and the overlay figures
    (``plots/<name>.png|svg``) every variant can draw."""
    study, pairs, docs = _documents(session, study_id, owner, partial)
    base = f"/v1/studies/{study.id}/plots"
    return {"study_id": study.id, "name": study.name, "status": aggregate([j.status for _, j in pairs]),
            "labels": [link.label for link, _ in pairs],
            "variants": [{"index": link.index, "label": link.label, "job_id": job.id, "status": job.status,
                          "results": doc} for (link, job), doc in zip(pairs, docs)],
            "figures": [{**spec, "png": f"{base}/{spec['name']}.png", "svg": f"{base}/{spec['name']}.svg"}
                        for spec in solver.study.figure_specs(docs)]}


def overlay_plot(session: Session, study_id: str, owner: str | None, name: str, fmt: str, partial: bool,
                 units: display.Units = "si") -> bytes:
    """The overlay ``name`` (:func:`solver.study.draw_overlay`), one line per variant, the legend naming each,
    in ``units``."""
    _, pairs, docs = _documents(session, study_id, owner, partial)
    shown = [display.in_units(d, units) for d in docs]
    try:
        return figures.render(lambda: solver.study.draw_overlay(shown, [link.label for link, _ in pairs], name),
                              fmt, units)
    except KeyError:
        names = ", ".join(s["name"] for s in solver.study.figure_specs(docs))
        raise Refused(404, f"Plot not found; this study has, e.g.: {names}") from None
