"""``GET /v1/jobs/{id}/history?speed=V``: the time history of one speed of a job, computed on demand
(:mod:`app.service.history`); ``GET /v1/jobs/{id}/history/{panel}.png|.svg?speed=V`` draws one panel of it
(:data:`app.service.figures.PANELS`), in the units the dashboard shows (mm, m/s², kN).

A job over several trains (an envelope) needs ``train=<name>`` (a name of its results' ``envelope.trains``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import JSONResponse, Response

from app.api.deps import OwnerDep, SettingsDep
from app.models import ErrorPublic
from app.service import history
from app.service.figures import MEDIA

router = APIRouter(prefix="/v1/jobs", tags=["results"])

Speed = Annotated[float, Query(gt=0, description="One of the job's speeds [m/s]")]
MaxPoints = Annotated[int, Query(ge=100, le=200_000, description="Samples per series at most")]
Train = Annotated[str | None, Query(max_length=200, description="Of a job over several trains (an envelope): the "
                                                               "train, by its name in the results' envelope.trains")]


@router.get("/{job_id}/history", responses={200: {"description": "The time history at one speed"},
                                           404: {"model": ErrorPublic}, 422: {"model": ErrorPublic}})
def read_history(job_id: str, settings: SettingsDep, owner: OwnerDep, speed: Speed,
                 max_points: MaxPoints = history.DEFAULT_MAX_POINTS, train: Train = None) -> JSONResponse:
    """Time history of one of the job's speeds (computed now; the job need not have reached it); of a job
    over several trains, of the train named ``train``."""
    return JSONResponse(history.history(settings, job_id, speed, owner, max_points, train))


@router.get("/{job_id}/history/{panel}.{fmt}", response_class=Response,
            responses={404: {"model": ErrorPublic}, 422: {"model": ErrorPublic},
                       200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def read_history_plot(job_id: str, panel: str, fmt: Literal["png", "svg"], settings: SettingsDep, owner: OwnerDep,
                      speed: Speed, train: Train = None) -> Response:
    """One panel of the time history at ``speed``: ``deck-displacement``, ``deck-acceleration``,
    ``car-acceleration`` or ``contact``."""
    return Response(history.panel_plot(settings, job_id, panel, fmt, speed, owner, train), media_type=MEDIA[fmt])
