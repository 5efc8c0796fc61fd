"""``GET /v1/compare/plot.png|.svg``: one statistic of one monitor against speed for several jobs
on one figure, the legend naming each case (the paper's Figs. 6–27 compare vehicle models,
bridge models and damping ratios this way).  The dashboard's compare view downloads it."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response

from app.api.deps import RESULT_ERRORS, OwnerDep, ReadDep, UnitsQuery
from app.service import results
from app.service.figures import MEDIA

router = APIRouter(prefix="/v1/compare", tags=["results"])

Quantity = Literal["displacement", "acceleration", "moment"]
Stat = Literal["max", "min", "max_abs", "dmf", "dmf_min"]


@router.get("/plot.{fmt}", response_class=Response,
            responses={**RESULT_ERRORS, 422: {"description": "No compared job has that monitor and statistic"},
                       200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def compare_plot(fmt: Literal["png", "svg"], read: ReadDep, owner: OwnerDep,
                 job: Annotated[list[str], Query(min_length=1, max_length=20, description="Job ids, in legend order")],
                 monitor: Annotated[str, Query(min_length=1, max_length=80)],
                 quantity: Quantity, stat: Stat, units: UnitsQuery = "si") -> Response:
    """The jobs that have ``monitor``'s ``quantity.stat``, against speed (the speeds stored so far of
    unfinished jobs)."""
    filename = f"compare-{monitor}-{quantity}-{stat}.{fmt}"
    body = read(results.compare_plot, owner, job, monitor, quantity, stat, fmt, units)
    return Response(body, media_type=MEDIA[fmt],
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})
