"""Dependencies of the routes, named once as ``Annotated`` aliases, and what several routes declare alike.

The request bodies are parsed here by their request models: ``CaseRequest`` (:func:`solver.parse_case`) and
``JobRequest`` (:meth:`app.models.JobCreate.parse`), each raising a :class:`solver.CaseError` (422) with
every problem; ``JsonBody`` is the body as JSON (its hash keys idempotent requests).
"""

from __future__ import annotations

import hashlib
import hmac
import json
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

from fastapi import Depends, HTTPException, Query, Request

from app.core.config import Settings, get_settings
from app.core.db import session_scope
from app.display import Units
from app.models import ErrorPublic, JobCreate
from solver import Case, CaseError, parse_case
from solver.case import json_path

T = TypeVar("T")

SettingsDep = Annotated[Settings, Depends(get_settings)]


class Reader:
    """Runs one read of a route in its own short transaction: ``read(fn, *args)`` is ``fn(session, *args)``.

    The connection goes back to the pool when ``fn`` returns, before FastAPI validates and serialises the
    response (a request-scoped session would hold it meanwhile, and concurrent requests would queue on the
    pool); writes open their own short write transaction.
    """

    def __init__(self, settings: Settings):
        self.settings = settings

    def __call__(self, fn: Callable[..., T], *args: Any) -> T:
        with session_scope(self.settings) as session:
            return fn(session, *args)


def get_reader(settings: SettingsDep) -> Reader:
    return Reader(settings)


ReadDep = Annotated[Reader, Depends(get_reader)]


def owner_of(token: str) -> str:
    """The store's name of a token's owner: a hash, so tokens are never stored."""
    return hashlib.sha256(token.encode()).hexdigest()[:32]


def get_owner(request: Request, settings: SettingsDep) -> str | None:
    """The caller's owner id, or None when access control is off.

    Every configured token is compared in constant time, whatever matches;
    the token is never logged.
    """
    tokens = settings.tokens
    if not tokens:
        return None
    scheme, _, presented = request.headers.get("authorization", "").partition(" ")
    match = None
    if scheme.lower() == "bearer" and presented:
        for token in tokens:
            if hmac.compare_digest(presented.encode(), token.encode()):
                match = token
    if match is None:
        raise HTTPException(401, detail="A valid bearer token is required", headers={"WWW-Authenticate": "Bearer"})
    return owner_of(match)


OwnerDep = Annotated[str | None, Depends(get_owner)]


#: Deepest nesting of arrays and objects a body may have (a case needs 6).
MAX_DEPTH = 32


def _malformed(msg: str, loc: tuple = ()) -> CaseError:
    return CaseError([{"loc": list(loc), "path": json_path(loc), "msg": msg}])


def check_json(data: Any) -> None:
    """Refuse (422, naming the place) what no store keeps: nesting deeper than :data:`MAX_DEPTH`, and text
    with NUL characters or lone surrogates (in keys too)."""
    stack = [(data, ())]
    while stack:
        value, loc = stack.pop()
        if len(loc) > MAX_DEPTH:
            raise _malformed(f"nested more than {MAX_DEPTH} levels deep", loc[:MAX_DEPTH])
        if isinstance(value, dict):
            for key, item in value.items():
                _check_text(key, loc)
                stack.append((item, (*loc, key)))
        elif isinstance(value, list):
            stack.extend((item, (*loc, i)) for i, item in enumerate(value))
        elif isinstance(value, str):
            _check_text(value, loc)


def _check_text(text: str, loc: tuple) -> None:
    if "\x00" in text:
        raise _malformed("text with a NUL character (\\u0000)", loc)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise _malformed("text with a lone surrogate (\\ud800 to \\udfff without its pair): not Unicode text",
                         loc) from None


async def json_body(request: Request) -> Any:
    """The request body as JSON (``Content-Type: application/json``, else 415); malformed JSON is a 422 with
    the place of the error, and so is what :func:`check_json` refuses."""
    media_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media_type != "application/json":
        raise HTTPException(415, detail="The body must be JSON, sent with Content-Type: application/json")
    raw = await request.body()
    try:
        data = json.loads(raw)
    except RecursionError:
        raise _malformed(f"malformed JSON: nested more than {MAX_DEPTH} levels deep") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        where = f" at line {exc.lineno} column {exc.colno}" if isinstance(exc, json.JSONDecodeError) else ""
        msg = exc.msg if isinstance(exc, json.JSONDecodeError) else "the body is not UTF-8 text"
        raise _malformed(f"malformed JSON: {msg}{where}") from None
    check_json(data)
    return data


JsonBody = Annotated[Any, Depends(json_body)]


def case_request(body: JsonBody, _owner: OwnerDep) -> Case:
    """The body as a case (malformed JSON is refused first, then a caller without a valid token)."""
    return parse_case(body)


def job_request(body: JsonBody, _owner: OwnerDep) -> JobCreate:
    """The body as a job request (malformed JSON is refused first, then a caller without a valid token)."""
    return JobCreate.parse(body)


CaseRequest = Annotated[Case, Depends(case_request)]
JobRequest = Annotated[JobCreate, Depends(job_request)]

Offset = Annotated[int, Query(ge=0, le=1_000_000_000, description="Rows to skip")]
Partial = Annotated[bool, Query(description="While the job runs (or after it failed or was cancelled): "
                                            "the speeds stored so far, instead of 409")]
#: ``?units=`` of the plot routes: the API's SI (default) or the dashboard's (mm, kN·m, kN, a km/h axis).
UnitsQuery = Annotated[Units, Query(description="si: m, N m, N; display: mm, kN·m, kN and a km/h axis, "
                                                "as the dashboard shows them")]
#: The error responses of the routes that read a job's results.
RESULT_ERRORS = {404: {"model": ErrorPublic}, 409: {"model": ErrorPublic, "description": "The job is not finished"}}
