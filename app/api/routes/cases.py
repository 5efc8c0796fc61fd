"""``/v1/cases``: store a validated case, read it back."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Response

from app import service
from app.api.deps import JsonBody, OwnerDep, SessionDep, SettingsDep
from app.core import store
from app.core.db import CaseRow, session_scope
from app.models import CasePublic, ErrorPublic

router = APIRouter(prefix="/v1/cases", tags=["cases"])

CASE_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"$ref": "#/components/schemas/Case"}}}}}


def case_public(row: CaseRow) -> CasePublic:
    return CasePublic(id=row.id, name=row.name, created_at=row.created_at, case=row.document)


@router.post("", status_code=201, response_model=CasePublic, openapi_extra=CASE_BODY,
             responses={422: {"model": ErrorPublic, "description": "The case is not valid"}})
def create_case(body: JsonBody, settings: SettingsDep, owner: OwnerDep, response: Response) -> CasePublic:
    """Validate a case document (docs/case-reference.md) and store it."""
    case = service.parse_servable_case(body)
    with session_scope(settings, write=True) as session:
        row = store.add_case(session, case.model_dump(mode="json"), owner)
    response.headers["Location"] = f"/v1/cases/{row.id}"
    return case_public(row)


@router.get("/{case_id}", response_model=CasePublic, responses={404: {"model": ErrorPublic}})
def read_case(case_id: str, session: SessionDep, owner: OwnerDep) -> CasePublic:
    row = store.get_case(session, case_id, owner)
    if row is None:
        raise HTTPException(404, detail="Case not found")
    return case_public(row)
