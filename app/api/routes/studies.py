"""``/v1/studies``: parametric studies — one job per variant of a base case, followed as one study,
compared as JSON and as overlay plots (the work: :mod:`app.service.studies`; the study document:
:mod:`solver.study`)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Header, Query
from fastapi.responses import JSONResponse, Response

from app.api.deps import JsonBody, Offset, OwnerDep, Partial, ReadDep, SettingsDep, UnitsQuery
from app.models import ErrorPublic, ExampleStudiesPublic, StudiesPublic, StudyPublic
from app.service import studies
from app.service.figures import MEDIA

router = APIRouter(prefix="/v1/studies", tags=["studies"])


@router.get("/examples", response_model=ExampleStudiesPublic)
def list_example_studies(_owner: OwnerDep) -> ExampleStudiesPublic:
    """The shipped example studies (``examples/studies/*.json``): the paper's Examples 1–3."""
    return studies.example_studies()


@router.post("", status_code=202, response_model=StudyPublic,
             responses={422: {"model": ErrorPublic}, 404: {"model": ErrorPublic}, 429: {"model": ErrorPublic}})
def create_study(body: JsonBody, settings: SettingsDep, owner: OwnerDep,
                 idempotency_key: Annotated[str | None, Header(max_length=200)] = None) -> JSONResponse:
    """Queue one job per variation of the base case (``base``, ``base_case_id`` or ``base_example``).

    Every variant is validated as a whole case first; a 422 names each bad
    variation (``$.variations[i]...``) and nothing is stored.  A repeated
    ``Idempotency-Key`` returns the study it created (422 with another body).
    """
    study = studies.create_study(body, settings, owner, idempotency_key)
    return JSONResponse(study.model_dump(mode="json"), status_code=202, headers={"Location": f"/v1/studies/{study.id}"})


@router.get("", response_model=StudiesPublic)
def list_studies(read: ReadDep, owner: OwnerDep, limit: Annotated[int, Query(ge=1, le=100)] = 20,
                 offset: Offset = 0) -> StudiesPublic:
    """The caller's studies, newest first."""
    return read(studies.studies_page, owner, limit, offset)


@router.get("/{study_id}", response_model=StudyPublic, responses={404: {"model": ErrorPublic}})
def read_study(study_id: str, read: ReadDep, owner: OwnerDep) -> StudyPublic:
    return read(studies.read_study, study_id, owner)


@router.delete("/{study_id}", status_code=202, response_model=StudyPublic, responses={404: {"model": ErrorPublic}})
def cancel_study(study_id: str, settings: SettingsDep, owner: OwnerDep) -> StudyPublic:
    """Cancel every queued or running job of the study (finished ones stay as they are)."""
    return studies.cancel_study(settings, study_id, owner)


@router.get("/{study_id}/comparison", responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def read_comparison(study_id: str, read: ReadDep, owner: OwnerDep, partial: Partial = False) -> dict:
    """Per variant (in the study's order) its label, job and results document, and the overlay figures
    (``plots/<name>.png|svg``) every variant can draw."""
    return read(studies.comparison, study_id, owner, partial)


@router.get("/{study_id}/plots/{name}.{fmt}", response_class=Response,
            responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic},
                       200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_overlay(study_id: str, name: str, fmt: Literal["png", "svg"], read: ReadDep, owner: OwnerDep,
                 partial: Partial = False, units: UnitsQuery = "si") -> Response:
    """``<monitor>-<quantity>-<stat>`` against speed, one line per variant, the legend naming each
    (stat: dmf, dmf_min, max, min or max_abs)."""
    body = read(studies.overlay_plot, study_id, owner, name, fmt, partial, units)
    return Response(body, media_type=MEDIA[fmt],
                    headers={"Content-Disposition": f'inline; filename="study-{study_id[:8]}-{name}.{fmt}"'})
