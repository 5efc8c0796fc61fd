"""The case document as pydantic v2 models (docs/case-reference.md lists every field).

These models are the single definition of a case: the CLI, the API and the
worker all validate through :func:`parse_case`.

Units: SI throughout (m, kg, s, N, Pa); speeds in m/s.  Every field is typed,
signed, ranged and finite; unknown fields are refused.  Consistency checks
that span several fields (the element length divides every span and approach,
monitors lie on the model, the speed stays positive under braking) raise
errors located at the JSON path of the offending field.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache
from typing import Annotated, Any, ClassVar, Literal

from pydantic import ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator

from solver.case.base import DIVISION_RTOL, DampingRatio, Strict, detail, fail, non_negative, positive
from solver.case.consist import Consist, consist_of
from solver.case.library import HSLM_A, LIBRARY
from solver.case.vehicle import FullVehicle, HalfVehicle, MovingForceVehicle, Vehicle


class Train(Strict):
    """The paper's train: ``n_vehicles`` copies of the case's ``vehicle``."""

    n_vehicles: int = Field(ge=1, le=200, description="Number of identical vehicles N_v [-]")
    Ld: float = positive("m", "Rear bogie centre of a vehicle to front bogie centre of the next, L_d")

    kind: ClassVar[Literal["uniform"]] = "uniform"


class LibraryTrain(Strict):
    """A named load model (:mod:`solver.case.library`): EN 1991-2 HSLM-A1 … A10 as moving axle forces, or the
    paper's Table 1 train (``model`` full, half or moving_force; ``n_vehicles``, default 5)."""

    library: Literal[LIBRARY] = Field(  # type: ignore[valid-type]  # a Literal of the library's names
        description="HSLM-A1 … HSLM-A10 (EN 1991-2) or lou2007-table1")
    model: Literal["full", "half", "moving_force"] | None = Field(
        default=None, description="Vehicle model of lou2007-table1 (default full); HSLM-A is moving forces")
    n_vehicles: int | None = Field(default=None, ge=1, le=200, description="Vehicles of lou2007-table1 (default 5) [-]")

    kind: ClassVar[Literal["library"]] = "library"

    @model_validator(mode="after")
    def _fits_the_library(self) -> LibraryTrain:
        if self.library in HSLM_A:
            if self.model not in (None, "moving_force"):
                fail(("model",), self.model, f"{self.library} is a load model of moving axle forces: "
                      "leave model out (or give moving_force)")
            if self.n_vehicles is not None:
                fail(("n_vehicles",), self.n_vehicles, f"{self.library} has a fixed composition: leave n_vehicles out")
        return self


class _InConsist(Strict):
    Ld: float | None = Field(default=None, gt=0, description=(
        "Rear bogie centre of this vehicle to front bogie centre of the next, L_d; needed unless last [m]"))
    count: int = Field(default=1, ge=1, le=200, description="Copies of this vehicle in a row [-]")


class ConsistFull(FullVehicle, _InConsist):
    """A full vehicle (paper Fig. 2) of a consist."""


class ConsistHalf(HalfVehicle, _InConsist):
    """A half-vehicle pair (paper Fig. 5) of a consist."""


class ConsistMovingForce(MovingForceVehicle, _InConsist):
    """A vehicle of a consist as its four static axle loads."""


ConsistVehicle = Annotated[ConsistFull | ConsistHalf | ConsistMovingForce, Field(discriminator="model")]


class ConsistTrain(Strict):
    """Vehicles in running order (0 leads), each with its own masses, suspensions and geometry."""

    vehicles: list[ConsistVehicle] = Field(min_length=1, max_length=200, description=(
        "The vehicles from the leading one, each with its model, masses, suspensions, geometry, Ld and count"))

    kind: ClassVar[Literal["consist"]] = "consist"

    @property
    def n_vehicles(self) -> int:
        return sum(v.count for v in self.vehicles)

    @model_validator(mode="after")
    def _coupled(self) -> ConsistTrain:
        problems: list[tuple[tuple, Any, str]] = []  # located like pydantic's errors: through the union tag
        for k, v in enumerate(self.vehicles):
            nxt = v if v.count > 1 else (self.vehicles[k + 1] if k + 1 < len(self.vehicles) else None)
            if nxt is None:
                continue
            if v.Ld is None:
                problems.append((("vehicles", k, v.model, "Ld"), None, "a vehicle followed by another needs Ld, the "
                                 "distance "
                                 "from its rear bogie centre to the next vehicle's front bogie centre [m]"))
            elif v.Ld <= v.geometry.Lt + nxt.geometry.Lt:
                problems.append((("vehicles", k, v.model, "Ld"), v.Ld, f"Ld = {v.Ld} m puts this vehicle's rear axle "
                                 "behind "
                                 f"the next vehicle's front axle: it must exceed the two half axle bases "
                                 f"{v.geometry.Lt} + {nxt.geometry.Lt} m"))
        if sum(v.count for v in self.vehicles) > 200:
            problems.append((("vehicles",), None, "a consist has at most 200 vehicles"))
        if problems:
            raise ValidationError.from_exception_data(
                "Case", [detail(loc, value, msg, "value_inconsistent") for loc, value, msg in problems])
        return self


#: Most axles of a train given as a list of axles (as many as a consist of 200 four-axle vehicles).
MAX_AXLES = 800


class Axle(Strict):
    """One axle of a list of axles: where it is and what it carries."""

    x: float = non_negative("m", "Distance behind the train's first axle (0 for the first, then increasing "
                                 "towards the rear)")
    load: float = positive("N", "Static axle load P_h, carried as a moving force")


class AxleTrain(Strict):
    """Any train as moving axle forces: its axles in running order, ``x`` measured backwards from the first
    axle (x = 0 leads, every next axle further behind it), each with its static load (like HSLM-A)."""

    name: str | None = Field(default=None, min_length=1, max_length=100,
                             description="The train's name, used in the results (default train<k>)")
    axles: list[Axle] = Field(min_length=1, max_length=MAX_AXLES, description=(
        f"The axles from the first (x = 0) to the last, x increasing; at most {MAX_AXLES}"))

    kind: ClassVar[Literal["axles"]] = "axles"

    @model_validator(mode="after")
    def _in_running_order(self) -> AxleTrain:
        problems = []
        if self.axles[0].x != 0:
            problems.append((("axles", 0, "x"), self.axles[0].x, "x is measured from the first axle: the first "
                             f"axle is at x = 0, not {self.axles[0].x} m"))
        for k in range(1, len(self.axles)):
            if self.axles[k].x <= self.axles[k - 1].x:
                problems.append((("axles", k, "x"), self.axles[k].x, (
                    f"x must increase from axle to axle (towards the rear of the train): axle {k} at "
                    f"{self.axles[k].x} m is not behind axle {k - 1} at {self.axles[k - 1].x} m")))
        if problems:
            raise ValidationError.from_exception_data(
                "Case", [detail(loc, value, msg, "value_inconsistent") for loc, value, msg in problems])
        return self


def _train_form(value: Any) -> str | None:
    if isinstance(value, dict):
        for key, form in (("library", "library"), ("vehicles", "consist"), ("axles", "axles")):
            if key in value:
                return form
        return "uniform"
    return getattr(value, "kind", None)


AnyTrain = Annotated[
    Annotated[Train, Tag("uniform")] | Annotated[LibraryTrain, Tag("library")]
    | Annotated[ConsistTrain, Tag("consist")] | Annotated[AxleTrain, Tag("axles")],
    Discriminator(_train_form, custom_error_type="train_form",
                  custom_error_message="a train is {n_vehicles, Ld}, {library}, {vehicles: [...]} or {axles: [...]}"),
]


class Rail(Strict):
    """The rail, a Bernoulli–Euler beam over the whole model (approaches and bridges)."""

    E: float = positive("Pa", "Young's modulus of the rail E_r")
    I: float = positive("m^4", "Second moment of area of the rail I_r")
    mass_per_length: float = positive("kg/m", "Rail mass per length m_r")
    damping_ratio: DampingRatio = 0.0


class RailBed(Strict):
    """The continuous spring–damper layer between rail and support (ground on the approaches, decks on the
    bridges): per metre of rail."""

    stiffness: float = non_negative("N/m^2", "Rail-bed stiffness per length k_rb")
    damping: float = non_negative("N s/m^2", "Rail-bed damping per length c_rb")


class Track(Strict):
    """Rail on its bed over the approaches and the bridges; null: the wheels run on the decks directly."""

    left_approach: float = non_negative("m", "Track length on the left embankment")
    right_approach: float = non_negative("m", "Track length on the right embankment")
    rail_ends: Literal["pinned", "free"] = Field(default="pinned", description=(
        "The rail's ends: pinned (deflection 0) or free (on the bed only)"))
    rail: Rail = Field(description="The rail")
    bed: RailBed = Field(description="The rail bed")

    @model_validator(mode="after")
    def _rail_is_supported(self) -> Track:
        if self.rail_ends == "free" and self.bed.stiffness == 0:
            fail(("bed", "stiffness"), 0.0, "a rail with free ends needs a positive rail-bed stiffness "
                  "(otherwise it floats: it has rigid-body modes and no static solution)")
        return self


class Bridge(Strict):
    """One continuous deck over one or more spans, pinned at every pier and abutment; bridges follow each
    other without gaps, in the order given."""

    spans: list[Annotated[float, Field(gt=0, description="Span length [m]")]] = Field(
        min_length=1, max_length=100, description="Span lengths of one continuous deck [m]"
    )
    E: float = positive("Pa", "Young's modulus of the deck E_b")
    I: float = positive("m^4", "Second moment of area of the deck I_b")
    mass_per_length: float = positive("kg/m", "Deck mass per length m_b")
    damping_ratio: DampingRatio = 0.0

    @property
    def length(self) -> float:
        return float(sum(self.spans))


#: Names and labels: any text but control characters (NUL, line breaks, ...), which no store or figure keeps.
NO_CONTROL_CHARACTERS = r"^[^\x00-\x1f\x7f]*$"


class Mesh(Strict):
    """The finite-element mesh of rail and decks."""

    element_length: float = positive("m", "Length l of every bridge element (and of the rail's under the paper "
                                          "preset)")
    rail_element_length: float | None = Field(default=None, gt=0, description=(
        "Length l_r of every rail element, dividing element_length; default the largest element_length/n with "
        "β_r·l_r ≤ 0.35, β_r = (k_rb/(4 E_r I_r))^¼ (the paper preset: element_length) [m]"))


class SpeedRange(Strict):
    """Speeds start, start + step, …, stop (inclusive) [m/s]; at most 10 000."""

    start: float = positive("m/s", "First speed")
    stop: float = positive("m/s", "Last speed (inclusive)")
    step: float = positive("m/s", "Speed increment")

    @model_validator(mode="after")
    def _ordered(self) -> SpeedRange:
        if self.stop < self.start:
            fail(("stop",), self.stop, "stop must not be below start")
        if self.start < MIN_SPEED:
            fail(("start",), self.start, f"speeds start at {MIN_SPEED:g} m/s at least")
        intervals = self._intervals()
        if not intervals < MAX_SPEEDS:  # also inf: (stop - start) / step overflows
            given = f"about {intervals + 1:.3g}" if math.isfinite(intervals) else "more than 1e308"
            fail(("step",), self.step, f"the range gives {given} speeds; at most {MAX_SPEEDS} are allowed")
        return self

    def _intervals(self) -> float:
        """(stop − start) / step, inf when it overflows."""
        try:
            return (self.stop - self.start) / self.step
        except OverflowError:
            return math.inf

    @property
    def count(self) -> int:
        return int(math.floor(self._intervals() * (1 + 1e-12) + 1e-9)) + 1

    def values(self) -> list[float]:
        """The speeds start, start + step, ..., stop (inclusive) [m/s]."""
        return [round(self.start + i * self.step, 10) for i in range(self.count)]


MAX_SPEEDS = 10_000
MIN_SPEED = 1e-3  # m/s: slower is a static problem (and speeds are kept to 10 decimals)


class WilsonTheta(Strict):
    """Wilson-θ: linear acceleration over the stretched step θΔt.

    θ ≥ 1.37 is unconditionally stable; θ = 1.4 (the paper's) damps the
    highest modes a little, θ = 1 is the (conditionally stable) linear
    acceleration method.
    """

    method: Literal["wilson_theta"] = Field(description="The form tag: wilson_theta")
    theta: float = Field(default=1.4, ge=1.0, le=3.0, description="Wilson θ [-]")


class Newmark(Strict):
    """Newmark-β.  γ = 1/2 is second-order accurate with no numerical damping,
    γ > 1/2 damps; 2β ≥ γ ≥ 1/2 is unconditionally stable.  Presets: average
    acceleration (β = 1/4, γ = 1/2, the default) and linear acceleration
    (β = 1/6, γ = 1/2, stable for Δt ≤ 0.551 T)."""

    method: Literal["newmark"] = Field(description="The form tag: newmark")
    beta: float = Field(default=0.25, gt=0, le=1.0, description="Newmark β [-]")
    gamma: float = Field(default=0.5, ge=0.5, le=1.5, description="Newmark γ [-]")


Integrator = Annotated[WilsonTheta | Newmark, Field(discriminator="method")]


class Analysis(Strict):
    """The speed sweep and the time integration of each passage."""

    speeds: SpeedRange = Field(description="The speeds of the sweep (initial speeds where the train accelerates)")
    acceleration: float = Field(default=0.0, ge=-20, le=20, description="Train acceleration a [m/s^2]")
    time_steps: int = Field(default=2000, ge=10, le=1_000_000, description="Equal time steps over the passage [-]")
    dt_max: float | None = Field(default=None, gt=0, description="Largest time step allowed Δt_max [s]")
    integrator: Integrator = Field(default_factory=lambda: WilsonTheta(method="wilson_theta"), description=(
        "The time integrator: Wilson-θ or Newmark-β; default Wilson-θ with θ = 1.4 (the paper's)"))
    free_vibration_time: float = Field(default=0.0, ge=0, description="Free vibration after the train has left [s]")
    convergence_check: bool = Field(default=False, description=(
        "Solve the governing speeds again with Δt/2 and with the elements halved and report the change of each "
        "peak (the results' convergence block)"))
    time_step_refinement: int = Field(default=1, ge=1, le=16, description=(
        "Divide the time step that the rules give (time_steps, dt_max, the contact model's rule) by this factor: "
        "2 is the Δt/2 run of a convergence check [-]"))
    force_time_steps: bool = Field(default=False, description=(
        "Keep the case's time steps even where the time-step rule of the contact model asks for more (a warning "
        "says so); the paper preset always keeps them"))
    solution: Literal["finite_element", "modal", "auto"] = Field(default="finite_element", description=(
        "finite_element (the default); modal: the exact-in-time modal path for moving forces on simply supported "
        "decks without track (solver.solve.modal); auto: modal where it applies, finite elements elsewhere"))


#: One-sided PSDs of vertical profile irregularity that ``psd`` irregularities synthesise (solver.irregularity).
SPECTRA = ("german_low", "german_high", "fra_1", "fra_2", "fra_3", "fra_4", "fra_5", "fra_6")

_RAMP = Field(default=0.0, ge=0, description=(
    "Length over which r rises smoothly from 0 at the start of the running surface, and falls to 0 at its end [m]"))


class ProfileIrregularity(Strict):
    """A measured profile: samples (x, r), interpolated by a cubic spline (so r′ and r″ exist)."""

    kind: Literal["profile"] = Field(description="The form tag: profile")
    x: list[float] = Field(min_length=4, max_length=1_000_000, description="Sample positions, increasing [m]")
    r: list[Annotated[float, Field(ge=-0.1, le=0.1)]] = Field(
        min_length=4, max_length=1_000_000, description="Irregularity at x, downward positive [m]")
    ramp: float = _RAMP

    @model_validator(mode="after")
    def _samples(self) -> ProfileIrregularity:
        if len(self.r) != len(self.x):
            fail(("r",), len(self.r), f"there are {len(self.x)} positions x but {len(self.r)} values r")
        steps = [b - a for a, b in zip(self.x, self.x[1:])]
        if min(steps) <= 0:
            k = steps.index(min(steps)) + 1
            fail(("x", k), self.x[k], "the positions x must increase strictly")
        return self


class PsdIrregularity(Strict):
    """A random profile synthesised from a one-sided PSD (solver.irregularity): a sum of ``n_waves``
    cosines with wavelengths in [wavelength_min, wavelength_max] and random phases from ``seed``."""

    kind: Literal["psd"] = Field(description="The form tag: psd")
    spectrum: Literal[SPECTRA] = Field(  # type: ignore[valid-type]  # a Literal of the spectra's names
        description="german_low, german_high (high-speed track), fra_1 … fra_6")
    seed: int = Field(ge=0, le=2**63 - 1, description="Seed of the random phases [-]")
    wavelength_min: float = positive("m", "Shortest wavelength λ_min")
    wavelength_max: float = positive("m", "Longest wavelength λ_max")
    n_waves: int = Field(default=2000, ge=16, le=100_000, description="Number of cosines [-]")
    ramp: float = _RAMP

    @model_validator(mode="after")
    def _band(self) -> PsdIrregularity:
        if self.wavelength_max <= self.wavelength_min:
            fail(("wavelength_max",), self.wavelength_max, "wavelength_max must exceed wavelength_min")
        return self

    @property
    def period(self) -> float:
        """Length after which the synthesised profile repeats, 2π/ΔΩ [m]."""
        return self.n_waves / (1 / self.wavelength_min - 1 / self.wavelength_max)


class SinusoidIrregularity(Strict):
    """r(x) = A sin(2πx/λ)."""

    kind: Literal["sinusoid"] = Field(description="The form tag: sinusoid")
    amplitude: float = Field(ge=-0.1, le=0.1, description="Amplitude A [m]")
    wavelength: float = positive("m", "Wavelength λ")
    ramp: float = _RAMP


IrregularitySpec = Annotated[ProfileIrregularity | PsdIrregularity | SinusoidIrregularity,
                             Field(discriminator="kind")]


MONITOR_NAME = Field(min_length=1, max_length=80, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$", description=(
    "Name of the monitor in the results: letters, digits, _ . -"))


class BridgeMonitor(Strict):
    """Deflection, acceleration and bending moment of a deck at x."""

    name: str = MONITOR_NAME
    on: Literal["bridge"] = Field(description="The form tag: bridge")
    x: float = Field(ge=0, description="Position along the model [m]")
    bridge: int | None = Field(default=None, ge=0, description="Index of the bridge (0 first), needed at a joint [-]")


class RailMonitor(Strict):
    """Deflection, acceleration and bending moment of the rail at x."""

    name: str = MONITOR_NAME
    on: Literal["rail"] = Field(description="The form tag: rail")
    x: float = Field(ge=0, description="Position along the model [m]")


class VehicleMonitor(Strict):
    """Vertical displacement and acceleration of a car body (full or half vehicle model)."""

    name: str = MONITOR_NAME
    on: Literal["vehicle"] = Field(description="The form tag: vehicle")
    vehicle: int = Field(description="Vehicle in running order: 0 leading, -1 trailing [-]")
    point: Literal["cg", "rear_bogie", "front_bogie"] = Field(description=(
        "Point of the car body: its centre of gravity, or above the rear or front bogie centre"))


Monitor = Annotated[BridgeMonitor | RailMonitor | VehicleMonitor, Field(discriminator="on")]


class RigidContact(Strict):
    """The paper's contact: every wheel follows the rail (no separation); its contact force is recovered from
    the wheelset's equation."""

    model: Literal["rigid"] = Field(description="The form tag: rigid")


class HertzContact(Strict):
    """Each wheelset on its own DOF, on two Hertzian springs R = ((δ0 + y_w − w − r)₊ / G)^{3/2} per wheel
    (G = 4.57 R_w^−0.149 × 10⁻⁸ m/N^{2/3}, δ0 the static compression under P_h/2), with separation."""

    model: Literal["hertz"] = Field(description="The form tag: hertz")
    wheel_radius: float = Field(default=0.43, gt=0.1, le=1.0, description="Wheel radius R_w [m]")


Contact = Annotated[RigidContact | HertzContact, Field(discriminator="model")]

#: What ``"preset": "paper"`` means: the model of Lou, Yu & Zeng (2007) as the paper solved it.
PAPER_PRESET = ("rigid contact (wheels follow the rail), rail elements = deck elements, the wheels enter the "
                "modelled track at x = 0 from rest off it, the case's time steps as given")


class Checks(Strict):
    """Code checks over the speeds up to 1.2 × ``design_speed`` (EN 1991-2 6.4.6.2; :mod:`solver.post.checks`).
    A limit left out takes the code's value."""

    design_speed: float = positive("m/s", "Design (maximum line) speed v_d; checked up to 1.2 v_d")
    track: Literal["ballasted", "direct_fastening"] = Field(
        default="ballasted", description="Track form: deck acceleration limit 3.5 (ballasted) or 5 m/s^2 "
                                         "(direct fastening), EN 1990 A2.4.4.2.1(4)P")
    deck_acceleration_limit: float | None = Field(default=None, gt=0, description=(
        "Peak deck acceleration limit [m/s^2]; default by track form"))
    comfort: Literal["very_good", "good", "acceptable"] = Field(
        default="very_good", description="Level of comfort: car-body acceleration 1.0, 1.3 or 2.0 m/s^2 "
                                         "(EN 1990 A2.4.4.3.1, Table A2.9)")
    car_body_acceleration_limit: float | None = Field(default=None, gt=0, description=(
        "Car-body vertical acceleration limit [m/s^2]; default by comfort level"))
    deflection_span_ratio: float = Field(default=600.0, gt=0, description=(
        "Deck deflection limit L/ratio of the monitor's span (EN 1990 A2.4.4.2.3(1): L/600) [-]"))
    dynamic_enhancement_limit: float | None = Field(default=None, gt=0, description=(
        "Limit of φ'_dyn = max(y_dyn/y_stat) − 1 (EN 1991-2 6.4.6.5); none: reported only [-]"))
    unloading_ratio_limit: float = Field(default=0.6, gt=0, le=1, description=(
        "Limit of the wheel unloading ratio ΔP/P = (P_h − R_h)/P_h over the bridges, R_h low-pass filtered at "
        "20 Hz (running safety) [-]"))
    contact_loss_time_limit: float = Field(default=0.0, ge=0, description=(
        "Largest total time of lost wheel–rail contact (R_h ≤ 0) over the bridges at any speed [s]; 0: no loss"))


def _declare_editor_schema(schema: dict) -> None:
    """What the before-validators accept, declared in the JSON Schema: ``$schema`` and the HSLM-A family."""
    schema["properties"] = {"$schema": {"type": "string", "description": (
        "Where an editor finds this JSON Schema (for completion and checks); ignored by ttbi")}} | schema["properties"]
    if "train" not in schema["properties"]:  # the schema of the serialised case, which never holds train
        return
    schema["properties"]["train"]["anyOf"].append({
        "type": "object", "properties": {"library": {"const": "HSLM-A", "description": "The ten HSLM-A1 … A10"}},
        "required": ["library"], "additionalProperties": False})


class Case(Strict):
    """A whole train–track–bridge case.

    After parsing, the trains are one list, ``trains`` (a case given with ``train`` has a list of one);
    each entry keeps the form it was given in ({n_vehicles, Ld}, {library}, {vehicles}, {axles}) and resolves to
    its vehicles with :meth:`consist`.
    """

    model_config = ConfigDict(json_schema_extra=_declare_editor_schema)

    name: str = Field(min_length=1, max_length=200, pattern=NO_CONTROL_CHARACTERS,
                      description="Name of the case (in results, plots, reports)")
    preset: Literal["paper"] | None = Field(default=None, description=(
        f"paper: {PAPER_PRESET}; none: the defaults (Hertz contact, the rail continued beyond the modelled "
        "track, a rail mesh and time step chosen for the contact model)"))
    contact: Contact | None = Field(default=None, description=(
        "The wheel–rail contact model; default hertz (rigid under the paper preset)"))
    vehicle: Vehicle | None = Field(default=None, description="The vehicle a {n_vehicles, Ld} train repeats")
    train: AnyTrain | None = Field(default=None, exclude=True, description=(
        "The train (input only: a case given with train holds it as trains, a list of one); or give trains"))
    trains: list[AnyTrain] = Field(default_factory=list, min_length=1, max_length=20, description=(
        "The trains over the same structure; with several the results report each and their envelope; "
        "\"train\": {\"library\": \"HSLM-A\"} stands for the ten HSLM-A1 … A10"))
    track: Track | None = Field(description="The track (rail on its bed), or null: wheels on the decks")
    bridges: list[Bridge] = Field(min_length=1, max_length=50, description="The bridges, end to end in +x")
    mesh: Mesh = Field(description="The mesh")
    analysis: Analysis = Field(description="Speeds and time integration")
    monitors: list[Monitor] | None = Field(default=None, max_length=200, description=(
        "Points whose response the results report; default: midspan of every span (deck and rail), and the "
        "car bodies of the first and last vehicles"))
    irregularity: IrregularitySpec | None = Field(
        default=None, description="Vertical irregularity r(x) of the running surface (rail top, or the decks "
                                  "without track); none: smooth")
    checks: Checks | None = Field(default=None, description="Code checks in the results (EN 1990 A2, EN 1991-2)")

    @property
    def paper(self) -> bool:
        """Whether the case runs as the paper did (``"preset": "paper"``)."""
        return self.preset == "paper"

    @property
    def contact_model(self) -> RigidContact | HertzContact:
        """The contact model in force: the case's, else rigid under the paper preset and hertz otherwise."""
        if self.contact is not None:
            return self.contact
        return RigidContact(model="rigid") if self.paper else HertzContact(model="hertz")

    @property
    def hertz(self) -> bool:
        """Whether the wheels ride on Hertzian springs (their own DOFs)."""
        return self.contact_model.model == "hertz"

    @property
    def wheel_radius(self) -> float:
        """R_w of Hertz contact [m] (the default 0.43 m where the contact is rigid)."""
        contact = self.contact_model
        return contact.wheel_radius if isinstance(contact, HertzContact) else HertzContact(model="hertz").wheel_radius

    @property
    def bridges_length(self) -> float:
        return float(sum(b.length for b in self.bridges))

    @property
    def bridge_start(self) -> float:
        """x of the start of the first bridge [m]."""
        return self.track.left_approach if self.track else 0.0

    @property
    def bridge_starts(self) -> list[float]:
        """x of the start of each bridge [m]."""
        return [self.bridge_start + sum(b.length for b in self.bridges[:i]) for i in range(len(self.bridges))]

    @property
    def model_length(self) -> float:
        """Length of the modelled running surface (track, or the bridges) [m]."""
        extra = self.track.left_approach + self.track.right_approach if self.track else 0.0
        return self.bridges_length + extra

    @property
    def several_trains(self) -> bool:
        """Whether the case runs several trains (an envelope)."""
        return len(self.trains) > 1

    @property
    def single_train(self) -> AnyTrain:
        """The train of a one-train case (each case of :func:`solver.post.envelope.train_cases` has one)."""
        if len(self.trains) != 1:
            raise ValueError(f"the case has {len(self.trains)} trains: take one case per train (train_cases)")
        return self.trains[0]

    def consist(self, train: AnyTrain | None = None) -> Consist:
        """The vehicles of ``train`` (default: the case's single train) in running order."""
        return consist_of(train if train is not None else self.single_train, self.vehicle)

    def locate(self, x: float, bridge: int | None = None) -> Location:
        """Where ``x`` [m] is: the bridge (``bridge``, or the first that ends at or after x; the last beyond
        them) and the span of that bridge that contains x, within a relative tolerance of 1e-9."""
        starts = self.bridge_starts
        tol = 1e-9 * max(1.0, x)
        if bridge is None:
            bridge = next((i for i, b in enumerate(self.bridges) if x <= starts[i] + b.length + tol),
                          len(self.bridges) - 1)
        spans = self.bridges[bridge].spans
        at = starts[bridge]
        for j, span in enumerate(spans):
            if x <= at + span + tol or j == len(spans) - 1:
                return Location(bridge, j, starts[bridge], at, float(span))
            at += span
        raise AssertionError("unreachable: the last span returns")

    @model_validator(mode="before")
    @classmethod
    def _editor_schema(cls, data: Any) -> Any:
        """``"$schema"`` (where an editor finds the case's JSON Schema, for completion) is accepted and dropped."""
        if isinstance(data, dict) and "$schema" in data:
            if not isinstance(data["$schema"], str):
                fail(("$schema",), data["$schema"], "$schema is the address of the case's JSON Schema: a string")
            data = {k: v for k, v in data.items() if k != "$schema"}
        return data

    @model_validator(mode="before")
    @classmethod
    def _all_hslm_a(cls, data: Any) -> Any:
        """``"train": {"library": "HSLM-A"}`` is the ten HSLM-A trains."""
        if isinstance(data, dict) and data.get("train") == {"library": "HSLM-A"} and "trains" not in data:
            data = {k: v for k, v in data.items() if k != "train"}
            data["trains"] = [{"library": name} for name in HSLM_A]
        return data

    @model_validator(mode="after")
    def _consistent(self) -> Case:
        if self.contact is None:  # the default stated: a stored case keeps its contact model if the default changes
            self.contact = self.contact_model
        problems = list(_division_problems(self))
        if self.train is not None and self.trains:
            problems.append((("trains",), None, "give either train or trains, not both"))
        elif self.train is not None:  # one representation after parsing: a list of trains
            self.trains, self.train = [self.train], None
            problems += _train_dependent_problems(self, [("train",)])
        elif not self.trains:
            problems.append((("train",), None, "this field is required (a train, or trains: a list of them)"))
        else:
            problems += _train_dependent_problems(self, [("trains", k) for k in range(len(self.trains))])
        if problems:
            raise ValidationError.from_exception_data("Case", [detail(loc, value, msg) for loc, value, msg in problems])
        return self


@cache
def case_json_schema() -> dict:
    """The JSON Schema of the case document (draft 2020-12), as ``ttbi schema case`` and
    ``GET /v1/schemas/case.json`` give it."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": "ttbi case document"} | {k: v for k, v in Case.model_json_schema().items() if k != "title"}


def train_cases(case: Case) -> list[tuple[str, Case]]:
    """(name, one-train case) for every train of ``case``: library trains and named lists of axles by their name,
    others as ``train<k>``; a repeated name gets ``#<k>``.  A one-train case gives itself."""
    if not case.several_trains:
        return [(_train_name(case.trains[0], 0), case)]
    out, seen = [], set()
    for k, train in enumerate(case.trains):
        name = _train_name(train, k)
        if name in seen:
            name = f"{name}#{k}"
        seen.add(name)
        out.append((name, case.model_copy(update={"trains": [train]})))
    return out


def _train_name(train: AnyTrain, k: int) -> str:
    if train.kind == "library":
        return train.library
    return (train.name if train.kind == "axles" else None) or f"train{k}"


@dataclass(frozen=True)
class Location:
    """A place on the bridges (:meth:`Case.locate`): bridge and span index, the x where the bridge and the
    span start [m], and the span's length [m]."""

    bridge: int
    span: int
    bridge_start: float
    span_start: float
    span_length: float


def _train_dependent_problems(case: Case, where: list[tuple]) -> list:
    """Problems that need the trains (``where``: the JSON location of each); one shared by several trains is
    said once."""
    problems = list(_vehicle_problems(case))
    if problems:  # the checks below need the trains' vehicles
        return problems
    problems += _monitor_problems(case)
    for train in case.trains:
        consist = case.consist(train)
        for item in (list(_vehicle_monitor_problems(case, consist)) + list(_braking_problems(case, consist))
                     + list(_solution_problems(case, consist))):
            if all(item[0] != p[0] or item[2] != p[2] for p in problems):
                problems.append(item)
    return problems + list(_irregularity_problems(case))


def _vehicle_problems(case: Case):
    uniform = any(t.kind == "uniform" for t in case.trains)
    if uniform and case.vehicle is None:
        yield ("vehicle",), None, ("this field is required: the train {n_vehicles, Ld} repeats the case's vehicle "
                                   "(or give a library train or a consist of vehicles)")
    elif not uniform and case.vehicle is not None:
        yield ("vehicle",), "vehicle", ("this vehicle would not be used: a library train, a consist or a list of "
                                        "axles defines its own loads; remove the field")


def element_count(length: float, element_length: float) -> int:
    """Number of elements of length ``element_length`` in ``length`` of a validated case (which divides it)."""
    count = elements_in(length, element_length)
    if count is None:
        raise ValueError(f"the element length {element_length} m does not divide {length} m")
    return count


def elements_in(length: float, element_length: float) -> int | None:
    """Number of elements of length ``element_length`` in ``length``, or None if it does not divide."""
    ratio = length / element_length
    count = round(ratio)
    if abs(ratio - count) > DIVISION_RTOL * max(1.0, ratio):
        return None
    return int(count)


def _preset_problems(case: Case):
    if not case.paper:
        return
    if case.contact is not None and case.contact.model != "rigid":
        yield ("contact", "model"), case.contact.model, "the paper preset has rigid contact: remove contact"
    l_r = case.mesh.rail_element_length
    if l_r is not None and abs(l_r - case.mesh.element_length) > DIVISION_RTOL * case.mesh.element_length:
        yield ("mesh", "rail_element_length"), l_r, ("the paper preset meshes the rail like the decks: remove "
                                                     "rail_element_length")
    if case.analysis.force_time_steps:
        yield ("analysis", "force_time_steps"), True, "the paper preset keeps the case's steps anyway: remove it"


def _division_problems(case: Case):
    yield from _preset_problems(case)
    l = case.mesh.element_length
    l_r = case.mesh.rail_element_length
    if l_r is not None and elements_in(l, l_r) is None:
        yield ("mesh", "rail_element_length"), l_r, (f"the rail element length {l_r} m does not divide the "
                                                     f"element length {l} m")
    for i, bridge in enumerate(case.bridges):
        for j, span in enumerate(bridge.spans):
            if not elements_in(span, l):
                yield ("bridges", i, "spans", j), span, (f"the element length {l} m does not divide this span "
                                                         f"of {span} m")
    if case.track:
        for side in ("left_approach", "right_approach"):
            length = getattr(case.track, side)
            if elements_in(length, l) is None:
                yield ("track", side), length, f"the element length {l} m does not divide this approach of {length} m"


def _on_node(x: float, l: float) -> bool:
    return elements_in(x, l) is not None


def _monitor_problems(case: Case):
    """Problems of the monitors on beams, and repeated monitor names."""
    if not case.monitors:
        return
    seen: set[str] = set()
    l = case.mesh.element_length
    for k, monitor in enumerate(case.monitors):
        loc = ("monitors", k)
        if monitor.name in seen:
            yield loc + ("name",), monitor.name, f"the monitor name {monitor.name!r} is used twice"
        seen.add(monitor.name)
        if monitor.on == "vehicle":
            continue
        if not _on_node(monitor.x, l):
            yield loc + ("x",), monitor.x, (f"x = {monitor.x} m is not a mesh node (a multiple of the element "
                                            f"length {l} m)")
            continue
        if monitor.on == "rail":
            if case.track is None:
                yield loc + ("on",), monitor.on, "this case has no track, so there is no rail to monitor"
            elif monitor.x > case.model_length * (1 + DIVISION_RTOL):
                yield loc + ("x",), monitor.x, (f"x = {monitor.x} m is beyond the end of the track at "
                                                f"{case.model_length} m")
            continue
        yield from _bridge_monitor_problems(case, monitor, loc)


def _vehicle_monitor_problems(case: Case, consist: Consist):
    """Problems of the vehicle monitors with the train ``consist``."""
    models = consist.models
    n = len(models)
    for k, monitor in enumerate(case.monitors or []):
        if monitor.on != "vehicle":
            continue
        loc = ("monitors", k)
        if not any(m != "moving_force" for m in models):
            yield loc + ("on",), monitor.on, ("moving forces have no car body: vehicle monitors need the full or "
                                              "half model")
        elif not -n <= monitor.vehicle < n:
            yield loc + ("vehicle",), monitor.vehicle, f"the train has {n} vehicles: use 0..{n - 1} or -{n}..-1"
        elif models[monitor.vehicle] == "moving_force":
            yield loc + ("vehicle",), monitor.vehicle, (f"vehicle {monitor.vehicle} of the consist is a moving "
                                                       "force, which has no car body to monitor")


def _bridge_monitor_problems(case: Case, monitor: BridgeMonitor, loc: tuple):
    start, end = case.bridge_start, case.bridge_start + case.bridges_length
    tol = DIVISION_RTOL * max(1.0, end)
    if not start - tol <= monitor.x <= end + tol:
        yield loc + ("x",), monitor.x, (f"x = {monitor.x} m is not on a bridge (the bridges run from {start} m "
                                        f"to {end} m)")
        return
    starts = case.bridge_starts
    if monitor.bridge is not None:
        if monitor.bridge >= len(case.bridges):
            yield loc + ("bridge",), monitor.bridge, f"there are only {len(case.bridges)} bridges"
            return
        b0 = starts[monitor.bridge]
        b1 = b0 + case.bridges[monitor.bridge].length
        if not b0 - tol <= monitor.x <= b1 + tol:
            yield loc + ("x",), monitor.x, f"x = {monitor.x} m is not on bridge {monitor.bridge} ({b0} m to {b1} m)"
        return
    if any(abs(monitor.x - j) <= tol for j in starts[1:]):
        yield loc + ("bridge",), None, f"x = {monitor.x} m is a joint between two bridges: name the bridge"


def _braking_problems(case: Case, consist: Consist):
    a = case.analysis.acceleration
    if a >= 0:
        return
    distance = case.model_length + consist.length
    v0 = case.analysis.speeds.start
    if v0 * v0 + 2 * a * distance <= 0:
        yield ("analysis", "acceleration"), a, (
            f"with a = {a} m/s^2 the train starting at {v0} m/s stops before it has crossed the model"
        )
        return
    stop = v0 / -a  # [s] until the slowest train stands still
    passage = (math.sqrt(v0 * v0 + 2 * a * distance) - v0) / a
    tail = case.analysis.free_vibration_time
    if passage + tail >= stop:
        yield ("analysis", "free_vibration_time"), tail, (
            f"with a = {a} m/s^2 the train starting at {v0} m/s stands still {stop - passage:.3g} s after it has "
            f"left the model, within the free-vibration tail of {tail} s, and would then run back: a tail of at "
            f"most {0.99 * (stop - passage):.3g} s, or less braking"
        )


def modal_path_problem(case: Case, consist: Consist | None = None) -> str | None:
    """Why the modal path (:mod:`solver.solve.modal`) cannot run ``case`` with the train ``consist`` (default:
    every train of the case), or None where it can."""
    if case.track is not None:
        return "the case has a track (the modal path takes wheels directly on the decks)"
    if any(len(b.spans) != 1 for b in case.bridges):
        return "a bridge is continuous over several spans (the modal path takes simply supported single spans)"
    consists = [consist] if consist is not None else [case.consist(t) for t in case.trains]
    if any(m != "moving_force" for c in consists for m in c.models):
        return "the train has vehicles with suspensions (the modal path takes moving forces only)"
    if case.analysis.acceleration != 0:
        return "the train accelerates (the modal path takes a constant speed)"
    return None


def uses_modal(case: Case) -> bool:
    """Whether the case is solved by the modal path (``analysis.solution`` modal, or auto where it applies)."""
    solution = case.analysis.solution
    return solution == "modal" or (solution == "auto" and modal_path_problem(case) is None)


def _solution_problems(case: Case, consist: Consist):
    if case.analysis.solution == "modal":
        why = modal_path_problem(case, consist)
        if why:
            yield ("analysis", "solution"), "modal", f"the modal path does not apply: {why}; use finite_element or auto"


def _irregularity_problems(case: Case):
    spec = case.irregularity
    if spec is None:
        return
    if 2 * spec.ramp > case.model_length:
        yield ("irregularity", "ramp"), spec.ramp, (
            f"two ramps of {spec.ramp} m do not fit on the running surface of {case.model_length} m")
    if spec.kind == "profile":
        x0, x1 = spec.x[0], spec.x[-1]
        end = case.model_length
        if x0 > 0 or x1 < end * (1 - DIVISION_RTOL):
            yield ("irregularity", "x"), [x0, x1], (
                f"the samples run from {x0} m to {x1} m; they must cover the whole running surface, 0 to {end} m")
    elif spec.kind == "psd":
        length = case.model_length
        if spec.period < length:
            yield ("irregularity", "n_waves"), spec.n_waves, (
                f"{spec.n_waves} waves over the band repeat every {spec.period:.4g} m, less than the running surface "
                f"of {length} m: give more waves")


class CaseError(ValueError):
    """A case that cannot be used, with one ``{"loc", "path", "msg"}`` entry per problem."""

    def __init__(self, errors: list[dict]):
        self.errors = errors
        super().__init__("; ".join(f"{e['path']}: {e['msg']}" for e in errors))


def json_path(loc: tuple) -> str:
    """``('bridges', 0, 'spans', 1)`` → ``'$.bridges[0].spans[1]'``."""
    path = "$"
    for part in loc:
        path += f"[{part}]" if isinstance(part, int) else f".{part}"
    return path


_UNION_FIELDS = (("vehicle",), ("analysis", "integrator"), ("train",), ("irregularity",), ("contact",))


def _drop_union_tags(loc: tuple) -> tuple:
    """Discriminated unions insert their tag ("full", "newmark", "bridge", "consist", ...) into error
    locations, right after the union field (``vehicle``, ``integrator``, ``train``, ``irregularity``)
    or after the list index of a union list (``monitors[k]``, ``train.vehicles[k]``): drop it."""
    def union_site(head: tuple) -> bool:
        return head in _UNION_FIELDS or (len(head) == 2 and head[0] == "monitors" and isinstance(head[1], int)) or (
            len(head) == 3 and head[:2] == ("train", "vehicles") and isinstance(head[2], int)) or (
            len(head) == 2 and head[0] == "trains" and isinstance(head[1], int)) or (
            len(head) == 4 and head[0] == "trains" and head[2] == "vehicles" and isinstance(head[3], int))

    out: list = []
    just_dropped = False
    for part in loc:
        if isinstance(part, str) and union_site(tuple(out)) and not just_dropped:
            just_dropped = True  # the tag; what follows it is a field of the union member
            continue
        out.append(part)
        just_dropped = False
    return tuple(out)


def describe_errors(error: ValidationError) -> list[dict]:
    """Turn a pydantic error into ``[{"loc", "path", "msg"}]`` a person can read."""
    out = []
    for e in error.errors(include_url=False):
        loc = e["loc"] if e["type"] == "case_inconsistent" else _drop_union_tags(e["loc"])
        message = e["msg"]
        if e["type"] == "extra_forbidden":
            message = "unknown field (not part of the case document)"
        elif e["type"] == "missing":
            message = "this field is required"
        out.append({"loc": list(loc), "path": json_path(loc), "msg": message})
    return out


def parse_case(data: Any) -> Case:
    """Validate a case given as a dict, a JSON string or JSON bytes.

    Raises
    ------
    CaseError
        With one entry per bad field: its JSON path and what is wrong.
    """
    try:
        if isinstance(data, (str, bytes, bytearray)):
            try:
                data = json.loads(data)
            except json.JSONDecodeError as exc:
                raise CaseError([{"loc": [], "path": "$", "msg": f"malformed JSON: {exc.msg} at line {exc.lineno} "
                                                                 f"column {exc.colno}"}]) from None
            except UnicodeDecodeError as exc:  # bytes that are not UTF-8 (or UTF-16/32) text
                raise CaseError([{"loc": [], "path": "$", "msg": f"malformed JSON: the text is not UTF-8 "
                                                                 f"({exc.reason} at byte {exc.start})"}]) from None
        return Case.model_validate(data)
    except ValidationError as exc:
        raise CaseError(describe_errors(exc)) from None


def load_case(path: str) -> Case:
    """Read and validate a case file."""
    with open(path, "rb") as f:
        return parse_case(f.read())
