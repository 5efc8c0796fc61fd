"""``GET /v1/compare/plot.png|.svg``: one statistic of one monitor against speed for several jobs
on one figure, the legend naming each case (the paper's Figs. 6–27 compare vehicle models,
bridge models and damping ratios this way).  The dashboard's compare view downloads it."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response

import solver
from solver.post import plots
from app.api.deps import OwnerDep, SessionDep
from app import display
from app.api.routes.results import ERRORS, MEDIA, UnitsQuery, document

router = APIRouter(prefix="/v1/compare", tags=["results"])

Quantity = Literal["displacement", "acceleration", "moment"]
Stat = Literal["max", "min", "max_abs", "dmf", "dmf_min"]


def labels_of(documents: list[dict], job_ids: list[str]) -> list[str]:
    """The case names, with the job id where two compared jobs have the same case name."""
    names = [d.get("case_name") or "case" for d in documents]
    return [f"{n} (job {j[:8]})" if names.count(n) > 1 else n for n, j in zip(names, job_ids)]


@router.get("/plot.{fmt}", response_class=Response,
            responses={**ERRORS, 422: {"description": "No compared job has that monitor and statistic"},
                       200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def compare_plot(fmt: Literal["png", "svg"], session: SessionDep, owner: OwnerDep,
                 job: Annotated[list[str], Query(min_length=1, max_length=20, description="Job ids, in legend order")],
                 monitor: Annotated[str, Query(min_length=1, max_length=80)],
                 quantity: Quantity, stat: Stat, units: UnitsQuery = "si") -> Response:
    """The jobs that have ``monitor``'s ``quantity.stat``, against speed (the speeds stored so far of
    unfinished jobs)."""
    documents = [display.in_units(document(session, j, owner, partial=True), units) for j in job]
    kept = [(d, j) for d, j in zip(documents, job)
            if isinstance(d["monitors"].get(monitor, {}).get(quantity), dict) and stat in d["monitors"][monitor][quantity]]
    if not kept:
        raise solver.CaseError([{"loc": ["query", "monitor"], "path": "$.query.monitor",
                                 "msg": f"none of these jobs has {quantity}.{stat} at a monitor {monitor!r}"}])
    docs, ids = [d for d, _ in kept], [j for _, j in kept]
    ax = plots.plot_compare(docs, monitor, quantity, stat, labels=labels_of(docs, ids))
    return Response(display.figure_bytes(ax, fmt, units), media_type=MEDIA[fmt],
                    headers={"Content-Disposition": f'attachment; filename="compare-{monitor}-{quantity}-{stat}.{fmt}"'})
