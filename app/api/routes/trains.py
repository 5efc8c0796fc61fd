"""``POST /v1/trains/axles``: a train given by its axles, from CSV (the dashboard's upload of a train): the body
``{"csv": "x [m], load [N]\\n0, 172100\\n…", "name": "AVE"}`` gives ``{"name": "AVE", "axles": [{"x", "load"}, …]}``,
ready to be a case's ``train`` (:mod:`solver.case.axles_csv`); a problem is a 422 naming its line.  Nothing is
stored."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import JsonBody, OwnerDep
from app.models import AxlesFromCsv, ErrorPublic
from solver.case.axles_csv import axle_train_from_csv

router = APIRouter(prefix="/v1/trains", tags=["cases"])

BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"$ref": "#/components/schemas/AxlesFromCsv"}}}}}


@router.post("/axles", openapi_extra=BODY,
             responses={200: {"description": "The train: {name, axles: [{x [m], load [N]}, …]}"},
                        422: {"model": ErrorPublic, "description": "Not a train of axles, at the lines named"}})
def train_from_csv(body: JsonBody, _owner: OwnerDep) -> dict:
    """The train of axles in a CSV (a line per axle: x [m] from the first axle, load [N]; header optional)."""
    request = AxlesFromCsv.parse(body)
    return axle_train_from_csv(request.csv, request.name)
