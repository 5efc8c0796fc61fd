"""Trains as the model sees them: each vehicle's masses, suspensions and geometry, and bare axle forces.

Units: SI (m, kg, s, N).  Positions along the train are *offsets* behind
the leading axle (≤ 0, the train runs in +x); "positions from the head" in
the load-model tables are the same distances with the sign flipped.

A case's train takes one of four forms (:mod:`solver.case`):

* ``{"n_vehicles", "Ld"}`` — n copies of the case's ``vehicle`` (the paper);
* ``{"library": "HSLM-A1"}`` … ``"HSLM-A10"`` — EN 1991-2 (6.4.6.1.1 and
  Annex E) high-speed load model A as moving axle forces
  (:mod:`solver.case.library`);
* ``{"library": "lou2007-table1", "model", "n_vehicles"}`` — the paper's
  Table 1 vehicle, repeated (default: five full vehicles, L_d = 6 m);
* ``{"vehicles": [...]}`` — a consist in running order, each entry a
  vehicle (``full``, ``half`` or ``moving_force``) with its own masses,
  suspensions and geometry, ``Ld`` to the next vehicle and ``count``
  repeats.

All four resolve to one :class:`solver.case.Consist` (``case.consist()``),
and so here to one :class:`TrainLayout`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.case import Case


@dataclass(frozen=True)
class CarSpec:
    """One vehicle of a consist, resolved: its model, masses [kg, kg m²], suspensions [N/m, N s/m],
    geometry [m] and ``front``, the offset of its front bogie centre behind the leading axle (< 0)."""

    model: str
    m_c: float
    J_c: float
    m_t: float
    J_t: float
    m_w: float
    k_p: float
    c_p: float
    k_s: float
    c_s: float
    L1: float
    L2: float
    Lt: float
    front: float

    @property
    def has_dof(self) -> bool:
        return self.model != "moving_force"


@dataclass(frozen=True)
class TrainLayout:
    """Where the axles of a train are: its vehicles (``cars``, running order) or, for a load model of bare
    axle forces (HSLM-A), ``force_offsets`` and ``force_loads`` [m, N]; ``length`` leading to trailing axle [m]."""

    name: str
    cars: tuple[CarSpec, ...]
    force_offsets: np.ndarray
    force_loads: np.ndarray
    length: float

    @property
    def n_vehicles(self) -> int:
        return len(self.cars)


def _car(spec, front: float) -> CarSpec:
    """A :class:`CarSpec` from a validated vehicle block (:mod:`solver.case.vehicle`)."""
    moving = spec.model == "moving_force"
    primary, secondary = spec.primary, spec.secondary
    return CarSpec(
        model=spec.model, m_c=spec.car_body.mass, J_c=spec.car_body.pitch_inertia or 0.0,
        m_t=spec.bogie.mass, J_t=spec.bogie.pitch_inertia, m_w=spec.wheelset.mass,
        k_p=0.0 if moving or primary is None else primary.stiffness,
        c_p=0.0 if moving or primary is None else primary.damping,
        k_s=0.0 if moving or secondary is None else secondary.stiffness,
        c_s=0.0 if moving or secondary is None else secondary.damping,
        L1=spec.geometry.L1, L2=spec.geometry.L2, Lt=spec.geometry.Lt, front=front,
    )


def train_layout(case: Case) -> TrainLayout:
    """The axle layout of the train of a one-train case (:meth:`solver.case.Case.consist`)."""
    consist = case.consist()
    x = np.array(consist.axle_positions, dtype=float)
    return TrainLayout(consist.name, tuple(_car(spec, front) for spec, front in consist.vehicles), -x,
                       np.full(x.size, consist.axle_load), consist.length)


def train_summary(case: Case, vehicles) -> dict:
    """What the results document says about the train of a one-train case: its form (``uniform``, ``library``,
    ``consist``), library name, vehicle models, vehicles, axles, length [m] and weight (sum of the static axle
    loads) [N]; ``vehicles`` is the case's :class:`solver.model.vehicles.VehicleSet`."""
    train, layout = case.single_train, train_layout(case)
    out = {"kind": train.kind}
    if train.kind == "library":
        out["library"] = train.library
    out.update(models=sorted({c.model for c in layout.cars}) or ["moving_force"], n_vehicles=layout.n_vehicles,
               n_axles=int(vehicles.n_wheels), length=layout.length, weight=float(vehicles.load.sum()))
    return out
