"""``GET /v1/examples``: the example cases the project ships (``examples/cases/*.json``), for the
dashboard's picker.  Each is a valid case document (docs/case-reference.md).

The folder is looked for beside the source tree (an editable install) and then in the working
directory (the Docker image copies ``examples/`` to its working directory):
:func:`solver.study.example_folder`, where a study's ``base_example`` is looked for too.
"""

from __future__ import annotations

import json
from functools import lru_cache

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from app.api.deps import OwnerDep
from app.models import ErrorPublic
from solver.study import example_folder

router = APIRouter(prefix="/v1/examples", tags=["examples"])


class ExamplePublic(BaseModel):
    id: str = Field(description="File name without .json")
    name: str = Field(description="The case's name")
    case: dict = Field(description="The case document")


class ExamplesPublic(BaseModel):
    data: list[ExamplePublic]
    count: int


@lru_cache(maxsize=1)
def examples() -> tuple[ExamplePublic, ...]:
    """The shipped cases, by file name (none when the examples folder is not installed)."""
    folder = example_folder("cases")
    out = []
    for path in sorted(folder.glob("*.json")) if folder else ():
        case = json.loads(path.read_text(encoding="utf-8"))
        out.append(ExamplePublic(id=path.stem, name=case.get("name", path.stem), case=case))
    return tuple(out)


@router.get("", response_model=ExamplesPublic)
def list_examples(_owner: OwnerDep) -> ExamplesPublic:
    data = list(examples())
    return ExamplesPublic(data=data, count=len(data))


@router.get("/{example_id}", response_model=ExamplePublic, responses={404: {"model": ErrorPublic}})
def read_example(example_id: str, _owner: OwnerDep) -> ExamplePublic:
    for example in examples():
        if example.id == example_id:
            return example
    raise HTTPException(404, detail="Example not found")
