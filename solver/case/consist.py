"""A train resolved to its vehicles in running order: the input-level geometry of a train.

Units: SI (m, N).  Offsets are distances behind the leading axle (≤ 0; the
train runs in +x).  Every train form of the case (``{n_vehicles, Ld}`` with
the case's ``vehicle``, a library train, a consist of vehicles, a list of
axles) becomes the same thing here: a list of vehicle blocks with the offset
of each one's front bogie centre, and the train's length from leading to
trailing axle — or, for bare axle forces (HSLM-A, ``{"axles": [...]}``), its
axle positions and loads.

Vehicles follow each other at d = L1 + L2 + L_d (bogie centre to bogie
centre); inside a group of ``count`` equal vehicles the k-th front bogie
centre is at −s − L_t − k·d, s being the group's first axle behind the
train's leading axle, so one group reproduces the paper's
``{"n_vehicles", "Ld"}`` train to the last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pydantic import TypeAdapter

from solver.case.library import HSLM_A, LOU2007_LD, LOU2007_N_VEHICLES, LOU2007_TABLE1, hslm_a_axles
from solver.case.vehicle import Vehicle


@dataclass(frozen=True)
class Consist:
    """The vehicles of a train in running order (0 leads): ``vehicles`` pairs of (validated vehicle block,
    offset of its front bogie centre behind the leading axle [m]); for bare axle forces (HSLM-A, a list of
    axles) ``axle_positions`` from the head [m] and ``axle_loads`` P_h [N]; ``length`` leading to trailing
    axle [m]."""

    name: str
    vehicles: tuple[tuple[Any, float], ...]
    axle_positions: tuple[float, ...]
    axle_loads: tuple[float, ...]
    length: float

    @property
    def models(self) -> list[str]:
        """The vehicle model of each vehicle (``full``, ``half``, ``moving_force``), running order."""
        return [block.model for block, _ in self.vehicles]


def table1_vehicle(model: str):
    """The paper's Table 1 vehicle as a validated vehicle block of the given ``model``."""
    return TypeAdapter(Vehicle).validate_python({"model": model, **LOU2007_TABLE1})


def vehicle_groups(train, vehicle) -> list[tuple[Any, int, float]]:
    """The train as groups ``(vehicle block, count, Ld)`` in running order (bare axle forces: none); ``vehicle``
    is the case's vehicle, which a ``{n_vehicles, Ld}`` train repeats."""
    if train.kind == "axles":
        return []
    if train.kind == "uniform":
        return [(vehicle, train.n_vehicles, train.Ld)]
    if train.kind == "library":
        if train.library in HSLM_A:
            return []
        return [(table1_vehicle(train.model or "full"), train.n_vehicles or LOU2007_N_VEHICLES, LOU2007_LD)]
    return [(v, v.count, v.Ld if v.Ld is not None else 0.0) for v in train.vehicles]


def consist_of(train, vehicle) -> Consist:
    """The :class:`Consist` of ``train`` (``vehicle``: the case's, for ``{n_vehicles, Ld}`` trains)."""
    if train.kind == "library" and train.library in HSLM_A:
        N, D, d, P = HSLM_A[train.library]
        x = hslm_a_axles(N, D, d)
        return Consist(train.library, (), x, (P,) * len(x), x[-1])
    if train.kind == "axles":
        x = tuple(a.x for a in train.axles)
        return Consist(train.name or "axles", (), x, tuple(a.load for a in train.axles), x[-1])
    vehicles: list[tuple[Any, float]] = []
    start, length = 0.0, 0.0
    groups = vehicle_groups(train, vehicle)
    for i, (spec, count, Ld) in enumerate(groups):
        g = spec.geometry
        d = g.L1 + g.L2 + Ld
        for k in range(count):
            vehicles.append((spec, -start - g.Lt - k * d))
        length = start + ((count - 1) * d + g.L1 + g.L2 + 2 * g.Lt)
        if i + 1 < len(groups):
            start = start + g.Lt + count * d - groups[i + 1][0].geometry.Lt
    name = train.library if train.kind == "library" else train.kind
    return Consist(name, tuple(vehicles), (), (), length)
