"""``GET /v1/schemas/case.json`` and ``GET /v1/schemas/results.json``: the JSON Schemas of the case and
results documents (what ``ttbi schema case|results`` prints), for editors and clients.  Open like the
OpenAPI document: they describe the API, they hold no one's data."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from solver.case.schema import case_json_schema
from solver.post.results import results_schema

router = APIRouter(prefix="/v1/schemas", tags=["schemas"])

MEDIA = "application/schema+json"


@router.get("/case.json", response_class=JSONResponse, responses={200: {"content": {MEDIA: {}}}})
def read_case_schema() -> JSONResponse:
    """The case document: every field with its type, unit, default and range (docs/case-reference.md)."""
    return JSONResponse(case_json_schema(), media_type=MEDIA)


@router.get("/results.json", response_class=JSONResponse, responses={200: {"content": {MEDIA: {}}}})
def read_results_schema() -> JSONResponse:
    """The results document of a job (``GET /v1/jobs/{id}/results``) and of ``ttbi sweep``."""
    return JSONResponse(results_schema(), media_type=MEDIA)
