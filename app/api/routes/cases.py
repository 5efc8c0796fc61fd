"""``/v1/cases``: store a validated case, read it back."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.api.deps import CaseRequest, OwnerDep, ReadDep, SettingsDep
from app.core.db import CaseRow
from app.models import CasePublic, ErrorPublic
from app.service.jobs import case_or_404, store_case

router = APIRouter(prefix="/v1/cases", tags=["cases"])

CASE_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"$ref": "#/components/schemas/Case"}}}}}


def case_public(row: CaseRow) -> CasePublic:
    return CasePublic(id=row.id, name=row.name, created_at=row.created_at, case=row.document)


@router.post("", status_code=201, response_model=CasePublic, openapi_extra=CASE_BODY,
             responses={422: {"model": ErrorPublic, "description": "The case is not valid"}})
def create_case(case: CaseRequest, settings: SettingsDep, owner: OwnerDep, response: Response) -> CasePublic:
    """Validate a case document (docs/case-reference.md) and store it."""
    row = store_case(settings, case, owner)
    response.headers["Location"] = f"/v1/cases/{row.id}"
    return case_public(row)


@router.get("/{case_id}", response_model=CasePublic, responses={404: {"model": ErrorPublic}})
def read_case(case_id: str, read: ReadDep, owner: OwnerDep) -> CasePublic:
    return case_public(read(case_or_404, case_id, owner))
