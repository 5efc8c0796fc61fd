"""Vehicle models of a case: paper Fig. 2 (full), Fig. 5 (half) and moving forces.

Units: SI (m, kg, s, N).
"""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import Field, model_validator

from solver.case.base import Strict, fail, non_negative, positive


class CarBody(Strict):
    """The car body, on the secondary suspension."""

    mass: float = positive("kg", "Car-body mass m_c")
    pitch_inertia: float | None = Field(
        default=None, ge=0, description="Car-body pitch inertia J_c [kg m^2]; required by the full model"
    )


class Bogie(Strict):
    """Each of the two bogie frames, on the primary suspension."""

    mass: float = positive("kg", "Bogie-frame mass m_t")
    pitch_inertia: float = positive("kg m^2", "Bogie pitch inertia J_t")


class Wheelset(Strict):
    """Each of the four wheelsets: on its own DOF on Hertzian springs (the case's ``contact``, default), or following
    the rail (rigid contact, the paper preset)."""

    mass: float = positive("kg", "Wheelset mass m_w")


class Suspension(Strict):
    """A suspension stage: per bogie (secondary) or per wheelset (primary), a spring and a viscous damper."""

    stiffness: float = positive("N/m", "Spring stiffness k")
    damping: float = non_negative("N s/m", "Damping coefficient c")


class Geometry(Strict):
    """Where bogies and wheelsets are along the vehicle."""

    L1: float = positive("m", "Car-body CG to rear bogie centre L1")
    L2: float = positive("m", "Car-body CG to front bogie centre L2")
    Lt: float = positive("m", "Half the bogie axle base L_t")

    @model_validator(mode="after")
    def _bogies_do_not_overlap(self) -> Geometry:
        if self.L1 + self.L2 < 2 * self.Lt:
            fail(("Lt",), self.Lt, "the two bogies overlap: L1 + L2 must be at least 2·Lt")
        return self


class _VehicleBase(Strict):
    car_body: CarBody = Field(description="Car body")
    bogie: Bogie = Field(description="Bogie frame")
    wheelset: Wheelset = Field(description="Wheelset")
    geometry: Geometry = Field(description="Geometry")


class FullVehicle(_VehicleBase):
    """Paper Fig. 2: car body (y_c, θ_c), two bogies (y_t, θ_t), four wheelsets."""

    model: Literal["full"] = Field(description="The form tag: full")
    primary: Suspension = Field(description="Primary suspension (bogie to each wheelset), k_p, c_p")
    secondary: Suspension = Field(description="Secondary suspension (car body to each bogie), k_s, c_s")

    @model_validator(mode="after")
    def _needs_pitch_inertia(self) -> FullVehicle:
        if not self.car_body.pitch_inertia:
            fail(("car_body", "pitch_inertia"), self.car_body.pitch_inertia,
                  "the full vehicle model needs a positive car-body pitch inertia")
        return self


class HalfVehicle(_VehicleBase):
    """Paper Fig. 5: two two-wheelset half vehicles (y_c, y_t, θ_t) per vehicle."""

    model: Literal["half"] = Field(description="The form tag: half")
    primary: Suspension = Field(description="Primary suspension (bogie to each wheelset), k_p, c_p")
    secondary: Suspension = Field(description="Secondary suspension (car body to each bogie), k_s, c_s")


class MovingForceVehicle(_VehicleBase):
    """Static axle loads P_h only; suspensions, if given, are ignored."""

    model: Literal["moving_force"] = Field(description="The form tag: moving_force")
    primary: Suspension | None = Field(default=None, description="Ignored (moving forces have no suspension)")
    secondary: Suspension | None = Field(default=None, description="Ignored (moving forces have no suspension)")


Vehicle = Annotated[FullVehicle | HalfVehicle | MovingForceVehicle, Field(discriminator="model")]



def vehicle_models() -> dict[str, str]:
    """Every vehicle model of :data:`Vehicle` by its tag (``vehicle.model``), with what it is (its docstring's
    first line): ``{"full": "Paper Fig. 2: car body (y_c, θ_c), two bogies (y_t, θ_t), four wheelsets", …}``."""
    models = get_args(get_args(Vehicle)[0])
    return {get_args(cls.model_fields["model"].annotation)[0]: (cls.__doc__ or "").splitlines()[0].rstrip(".")
            for cls in models}
