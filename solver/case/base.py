"""Common ground of the case models: strict pydantic models and consistency errors at a JSON path.

Units: SI throughout (m, kg, s, N, Pa); speeds in m/s.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

#: 1 m/s = 3.6 km/h: speeds are given in m/s, design speeds are read in km/h.
KMH_PER_MS = 3.6

#: Relative tolerance with which the element length must divide a length.
DIVISION_RTOL = 1e-9


class Strict(BaseModel):
    """Base of every case model: strict types, no unknown fields, finite numbers."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


def positive(unit: str, description: str) -> Any:
    return Field(gt=0, description=f"{description} [{unit}]")


def non_negative(unit: str, description: str) -> Any:
    return Field(ge=0, description=f"{description} [{unit}]")


DampingRatio = Annotated[float, Field(ge=0, lt=1, description="Damping ratio ζ [-]")]

def detail(loc: tuple, value: Any, message: str, kind: str = "case_inconsistent") -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError(kind, message), loc=loc, input=value)


def fail(loc: tuple, value: Any, message: str) -> None:
    """Raise a consistency error from a nested model (its location passes through union tags)."""
    raise ValidationError.from_exception_data("Case", [detail(loc, value, message, "value_inconsistent")])


