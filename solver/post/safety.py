"""Running safety at one speed: wheel unloading and loss of contact over the bridges.

Units: SI (N, m, s).

From the contact forces R_h(t) of :class:`solver.post.measure.Measurements` (compression positive, NaN off
the running surface) and the static wheel loads P_h (paper eq. 28, :class:`solver.model.vehicles.VehicleSet`;
they differ between the bogies where L1 ≠ L2 and between the vehicles of a mixed consist):

* ``unloading_ratio`` = max over the wheels h and the instants while h is on a bridge of
  ΔP/P = (P_h − R̃_h)/P_h, R̃_h the force low-pass filtered at :data:`UNLOADING_FILTER_HZ` (Butterworth,
  zero phase, :func:`solver.post.signal.lowpass`, over the wheel's whole time on the modelled track) as
  running-safety assessments read it; ``unloading_ratio_raw`` the same of the raw force;
* ``max_contact_force`` — the largest raw R_h over the bridges [N];
* ``contact_loss_time`` — the total time [s] of R_h ≤ 0 over the bridges, summed over the wheels;
* ``contact_losses`` — each interval of R_h ≤ 0 over the bridges: wheel, vehicle, x where it starts [m] and its
  duration [s], the :data:`MAX_LOSSES` longest (``contact_loss_count`` counts them all).

Only wheels that hang from a vehicle with DOFs count: a moving force has no wheel dynamics, and a train of
moving forces has no running safety (None).
"""

from __future__ import annotations

import numpy as np

from solver.model.vehicles import VehicleSet
from solver.post.measure import Measurements
from solver.post.signal import lowpass

#: Cut-off of the low-pass filter of the contact force for the unloading ratio [Hz].
UNLOADING_FILTER_HZ = 20.0
#: Contact losses kept per speed (the longest), and in a results document.
MAX_LOSSES = 20


def running_safety(m: Measurements, vehicles: VehicleSet, bridge_start: float, bridge_end: float) -> dict | None:
    """The running-safety block of one speed (module docstring), or None for a train without vehicle DOFs.

    ``bridge_start``, ``bridge_end``: x [m] where the bridges start and end."""
    wheels = np.flatnonzero(vehicles.bogie_y >= 0)
    if wheels.size == 0:
        return None
    dt = m.dt
    tol = 1e-9
    ratio = ratio_raw = -np.inf
    max_force = -np.inf
    losses = []
    for h in wheels:
        force = m.contact[:, h]
        on_track = np.isfinite(force)
        over = on_track & (m.wheel_x[:, h] >= bridge_start - tol) & (m.wheel_x[:, h] <= bridge_end + tol)
        if not over.any():
            continue
        P = vehicles.load[h]
        filtered = np.full_like(force, np.nan)
        filtered[on_track] = lowpass(force[on_track], dt, UNLOADING_FILTER_HZ)  # the wheel's one stay on track
        ratio = max(ratio, float(np.max((P - filtered[over]) / P)))
        ratio_raw = max(ratio_raw, float(np.max((P - force[over]) / P)))
        max_force = max(max_force, float(np.max(force[over])))
        losses += _losses(over & (force <= 0), m.wheel_x[:, h], dt, int(h), int(vehicles.wheel_vehicle[h]))
    if not np.isfinite(ratio):  # no wheel with DOFs crossed the bridges
        return {"unloading_ratio": None, "unloading_ratio_raw": None, "max_contact_force": None,
                "contact_loss_time": 0.0, "contact_loss_count": 0, "contact_losses": []}
    losses.sort(key=lambda loss: -loss["duration"])
    return {"unloading_ratio": ratio, "unloading_ratio_raw": ratio_raw, "max_contact_force": max_force,
            "contact_loss_time": float(sum(loss["duration"] for loss in losses)), "contact_loss_count": len(losses),
            "contact_losses": losses[:MAX_LOSSES]}


def _losses(lost: np.ndarray, x: np.ndarray, dt: float, wheel: int, vehicle: int) -> list[dict]:
    """Each run of consecutive instants in ``lost``: its start x [m] and duration (instants × Δt) [s]."""
    return [{"wheel": wheel, "vehicle": vehicle, "x": float(x[s]), "duration": float((e - s) * dt)}
            for s, e in zip(*runs_of(lost))]


def runs_of(lost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first instant of each run of consecutive True in ``lost`` and the instant after its last."""
    edges = np.diff(np.concatenate(([0], lost.astype(np.int8), [0])))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
