"""Trains as the model sees them: each vehicle's masses, suspensions and geometry, and bare axle forces.

Units: SI (m, kg, s, N).  Positions along the train are *offsets* behind
the leading axle (≤ 0, the train runs in +x); "positions from the head" in
the load-model tables are the same distances with the sign flipped.

A case's train takes one of five forms (:mod:`solver.case`):

* ``{"n_vehicles", "Ld"}`` — n copies of the case's ``vehicle`` (the paper);
* ``{"library": "HSLM-A1"}`` … ``"HSLM-A10"`` — EN 1991-2 (6.4.6.1.1 and
  Annex E) high-speed load model A as moving axle forces
  (:mod:`solver.case.library`);
* ``{"library": "lou2007-table1", "model", "n_vehicles"}`` — the paper's
  Table 1 vehicle, repeated (default: five full vehicles, L_d = 6 m);
* ``{"vehicles": [...]}`` — a consist in running order, each entry a
  vehicle (``full``, ``half`` or ``moving_force``) with its own masses,
  suspensions and geometry, ``Ld`` to the next vehicle and ``count``
  repeats;
* ``{"axles": [{"x", "load"}, ...]}`` — any train as moving axle forces:
  x [m] behind the first axle (0, then increasing towards the rear), the
  static axle load [N].

All five resolve to one :class:`solver.case.Consist` (``case.consist()``),
and so here to one :class:`TrainLayout`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.case import Case
from solver.case.consist import vehicle_groups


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
    axle forces (HSLM-A, a list of axles), ``force_offsets`` and ``force_loads`` [m, N]; ``length`` leading to
    trailing axle [m]."""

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
                       np.array(consist.axle_loads, dtype=float), consist.length)


def train_summary(case: Case, vehicles) -> dict:
    """What the results document says about the train of a one-train case: its form (``uniform``, ``library``,
    ``consist``, ``axles``), library name (or the name of a list of axles), vehicle models, vehicles, axles,
    length [m] and weight (sum of the static axle loads) [N]; ``vehicles`` is the case's
    :class:`solver.model.vehicles.VehicleSet`."""
    train, layout = case.single_train, train_layout(case)
    out = {"kind": train.kind}
    if train.kind == "library":
        out["library"] = train.library
    elif train.kind == "axles" and train.name:
        out["name"] = train.name
    out.update(models=sorted({c.model for c in layout.cars}) or ["moving_force"], n_vehicles=layout.n_vehicles,
               n_axles=int(vehicles.n_wheels), length=layout.length, weight=float(vehicles.load.sum()))
    return out


#: Axles closer than this belong to one bogie (or one axle group) when a train is given by its axles [m].
BOGIE_SPAN = 4.0


def characteristic_length(case: Case) -> tuple[float | None, str]:
    """The distance d [m] at which the loads of the train of a one-train case repeat, for the resonance speeds
    v = d·f/n, and how it was found (or why there is none).

    Vehicles: d = L1 + L2 + L_d, where every coupled vehicle has the same; bare axle forces (HSLM-A, a list of
    axles): the most frequent distance between neighbouring bogie centres (axles closer than
    :data:`BOGIE_SPAN` form a bogie), the coach length of an articulated train."""
    consist = case.consist()
    if consist.vehicles:
        groups = vehicle_groups(case.single_train, case.vehicle)
        coupled = [(spec.geometry, Ld) for k, (spec, count, Ld) in enumerate(groups)
                   if count > 1 or k + 1 < len(groups)]  # followed by another vehicle
        lengths = {round(g.L1 + g.L2 + Ld, 9) for g, Ld in coupled}
        if len(lengths) != 1:
            return None, ("the train has a single vehicle" if not lengths else
                          "the coupled vehicles differ in length")
        g, Ld = coupled[0]
        return lengths.pop(), f"d = L1 + L2 + Ld = {g.L1:g} + {g.L2:g} + {Ld:g} m"
    x = np.array(consist.axle_positions)
    breaks = np.flatnonzero(np.diff(x) > BOGIE_SPAN) + 1
    centres = [float(np.mean(group)) for group in np.split(x, breaks)]
    if len(centres) < 3:
        return None, "the train has fewer than three axle groups"
    spacings, counts = np.unique(np.round(np.diff(centres), 6), return_counts=True)
    d = float(spacings[np.argmax(counts)])
    return d, f"d = {d:g} m, the most frequent distance between neighbouring bogie centres"


def resonance_speeds(d: float, frequency_hz: float, count: int = 8) -> list[float]:
    """v_n = d·f/n [m/s], n = 1 … ``count``: the speeds at which loads repeating every d [m] excite a mode
    of frequency f [Hz] every n-th period."""
    return [d * frequency_hz / n for n in range(1, count + 1)]
