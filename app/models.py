"""Public schemas of the API.  The case itself is the solver's :class:`solver.case.Case`, defined once.

The request models parse their request: :meth:`JobCreate.parse` validates a
``POST /v1/jobs`` body, the case and the speeds with it, and raises a
:class:`solver.case.CaseError` with every problem at once.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from solver.case import Case, CaseError, SpeedRange, describe_errors, json_path, parse_case

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class CasePublic(BaseModel):
    id: str
    name: str
    created_at: datetime
    case: Case


class JobCreate(BaseModel):
    """Either a stored case (``case_id``) or a case document (``case``), and optionally other speeds."""

    model_config = ConfigDict(extra="forbid")
    case_id: str | None = Field(None, description="Id of a case stored with POST /v1/cases")
    case: Case | None = Field(None, description="A case document (stored with the job)")
    speeds: SpeedRange | None = Field(None, description="Speeds to run instead of the case's [m/s]")

    @classmethod
    def parse(cls, body: Any) -> JobCreate:
        """The request of a ``POST /v1/jobs`` body, its case parsed by :func:`solver.parse_case`.

        Raises
        ------
        solver.case.CaseError
            With every problem of the body, of its case (``$.case...``) and of its speeds (``$.speeds...``).
        """
        if not isinstance(body, dict):
            raise CaseError([_problem([], "the body must be a JSON object")])
        errors = [_problem([key], "unknown field (use case_id, case and speeds)")
                  for key in sorted(set(body) - set(cls.model_fields))]
        case_id, case, speeds = body.get("case_id"), None, None
        if (case_id is None) == (body.get("case") is None):
            errors.append(_problem([], "give exactly one of case_id (a stored case) and case (a case document)"))
        if case_id is not None and not isinstance(case_id, str):
            errors.append(_problem(["case_id"], "the case id must be a string"))
        if body.get("case") is not None:
            try:
                case = parse_case(body["case"])
            except CaseError as exc:
                errors += [_problem(["case", *e["loc"]], e["msg"]) for e in exc.errors]
        if body.get("speeds") is not None:
            try:
                speeds = SpeedRange.model_validate(body["speeds"])
            except ValidationError as exc:  # described as the solver does
                errors += [_problem(["speeds", *e["loc"]], e["msg"]) for e in describe_errors(exc)]
        if errors:
            raise CaseError(errors)
        return cls.model_construct(case_id=case_id, case=case, speeds=speeds)


class AxlesFromCsv(BaseModel):
    """A train given by its axles as CSV text (the dashboard's upload): x [m] and load [N] per line."""

    model_config = ConfigDict(extra="forbid")
    csv: str = Field(max_length=1_000_000, description="The CSV: a line per axle, x [m] behind the first axle and "
                                                       "its load [N]; a header line x, load optional")
    name: str | None = Field(None, min_length=1, max_length=100, description="The train's name")

    @classmethod
    def parse(cls, body: Any) -> AxlesFromCsv:
        """The request of a ``POST /v1/trains/axles`` body, or a CaseError naming each bad field."""
        try:
            return cls.model_validate(body)
        except ValidationError as exc:
            raise CaseError(describe_errors(exc)) from None


def _problem(loc: list, msg: str) -> dict:
    return {"loc": loc, "path": json_path(tuple(loc)), "msg": msg}


class Progress(BaseModel):
    done: int = Field(description="Speeds stored")
    total: int = Field(description="Speeds of the job")


class JobPublic(BaseModel):
    id: str
    case_id: str
    status: JobStatus
    progress: Progress
    speeds: list[float] = Field(description="The job's speeds [m/s]")
    size: float = Field(description="DOF × time steps × speeds")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    error: str | None
    links: dict[str, str]


class JobsPublic(BaseModel):
    data: list[JobPublic]
    count: int = Field(description="Jobs in all (every page)")
    limit: int
    offset: int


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


class ProblemDetail(BaseModel):
    loc: list[Any]
    path: str = Field(description="JSON path of the bad field, e.g. $.bridges[0].spans[1]")
    msg: str


class ErrorPublic(BaseModel):
    detail: str
    errors: list[ProblemDetail] | None = None


class ComponentHealth(BaseModel):
    ok: bool
    backend: str | None = None
    error: str | None = None


class HealthPublic(BaseModel):
    status: Literal["ok", "degraded"]
    database: ComponentHealth
    broker: ComponentHealth
    access_control: bool
