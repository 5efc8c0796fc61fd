"""From a state history to what an engineer reads: monitor series and wheel–rail contact forces.

Shared by both solution paths and by the static reference.

* Deflection and acceleration at a beam node are its w DOF (zero at a support).
* Bending moment M = −EI w″ (sagging positive) at a node is recovered from the
  end forces of the elements beside it, f_e = K_e u_e + C_e u̇_e + M_e ü_e −
  f_ext (rail bed included, wheel loads N_hᵀR_h on the running surface):
  M = −f_e[θ2] at the right end of the element on the left, +f_e[θ1] at the
  left end of the one on the right; the mean of the two is reported.
* Under a wheel the moment has a kink: at a point of the running surface (the rail, or a deck without track)
  it peaks when a wheel crosses the point, between two steps, and the steps miss the peak by up to
  β Δx of it (Δx the distance a wheel travels in a step; 7.5 % at β_r = 1.4 /m and Δx = 5.4 cm).  Each
  crossing of a node between two elements is read from the four steps around it (:func:`crossing_moments`),
  and the moment's peaks (``max``, the static reference's ``static_max``) include these readings
  (:func:`peak_samples`); the series stays as stepped.  Not under the paper preset, whose peaks are those of
  the series.
* Contact force of wheel h (N, compression positive):
  R_h = P_h − m_w ÿ_w − k_p (y_w − y_pt) − c_p (ẏ_w − ẏ_pt) with
  y_w = N q + r, ẏ_w = N q̇ + v N′q + v r′,
  ÿ_w = N q̈ + 2v N′q̇ + (v² N″ + a N′) q + v² r″ + a r′ and y_pt = y_t ∓ L_t θ_t (rigid contact);
  with Hertz contact the force of the wheelset's springs, R_h = 2 ((δ0 + y_w − N q − r)₊ / G)^{3/2}
  (:mod:`solver.solve.contact`).  Where the rail continues beyond the modelled track, the contact force is
  reported on the modelled track only (NaN elsewhere).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from solver.case.size import CROSSING_BETA_DX, STATIC_CROSSING_BETA_DX, crossings_readable, rail_beta
from solver.model import Model, MonitorPoint
from solver.model.irregularity import Irregularity, smooth
from solver.model.kinematics import Motion, wheel_shapes_over_time


@dataclass
class Measurements:
    """Series at the instants ``time``: per monitor ``{"displacement", "acceleration", "moment"}``
    (moment absent on vehicles), the contact force (T, W) of each wheel, NaN off the running surface, and
    the wheels' positions x (T, W) [m]; ``crossings``: per monitor on the running surface, its moment at the
    instants wheels cross it (:func:`crossing_moments`) [N m]."""

    time: np.ndarray
    monitors: dict[str, dict[str, np.ndarray]]
    contact: np.ndarray
    wheel_x: np.ndarray
    crossings: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def dt(self) -> float:
        """The time step of the series [s] (0 for a single instant)."""
        return float(self.time[1] - self.time[0]) if self.time.size > 1 else 0.0


def _gather(X: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """X[:, dofs] with zero where a DOF is fixed (−1); ``dofs`` may be (T, ..., 4) aligned with X's rows."""
    safe = np.maximum(dofs, 0)
    if dofs.ndim == 1:
        values = X[:, safe]
    else:
        values = np.take_along_axis(X, safe.reshape(X.shape[0], -1), axis=1).reshape(dofs.shape)
    return np.where(dofs >= 0, values, 0.0)


def measure(model: Model, U: np.ndarray, V: np.ndarray | None, A: np.ndarray | None, time: np.ndarray,
            motion: Motion, irregularity: Irregularity = smooth, static: bool = False,
            columns: np.ndarray | None = None, contact: np.ndarray | None = None) -> Measurements:
    """Monitor series and contact forces of the states (U, V, A) at ``time``.

    ``static=True``: the states are static solutions (V = A = 0) of the structure alone and every wheel on
    the running surface carries exactly its static load P_h.  ``columns``: U, V, A hold only some DOFs
    (``columns[dof]`` the column of each, −1 not kept; :class:`solver.solve.states.StateHistory`), and
    ``contact`` the contact forces the solution path computed.
    """
    n_s = model.n_structure
    vehicle: slice | np.ndarray
    if columns is None:
        Us = U[:, :n_s]
        Vs = V[:, :n_s] if V is not None else None
        As = A[:, :n_s] if A is not None else None
        structure, vehicle = np.arange(n_s), slice(n_s, None)
    else:
        Us, Vs, As = U, V, A
        structure, vehicle = columns[:n_s], columns[n_s:]
    veh = model.vehicles
    x_lead = motion.position(time)
    shapes, element = wheel_shapes_over_time(x_lead, model.running_offset, model.l_run, model.running_dofs.shape[0])
    on = element >= 0
    wheel_x = x_lead[:, None] + veh.offset[None, :]
    if contact is not None:
        contact = np.where(on, contact, np.nan)
    elif static or veh.n_dof == 0:
        contact = np.where(on, veh.load[None, :], np.nan)
    elif model.case.hertz:
        contact = _hertz_contact(model, U, shapes, element, wheel_x, irregularity)
    else:
        contact = _contact(model, U, V, A, shapes, element, motion.speed(time), motion.a, x_lead, irregularity)
    on_rail = contact  # every wheel on the running surface, the rail's continuation included (for the moments)
    if model.running_start < 0:  # the rail's continuation: report the modelled track only
        tol = 1e-9 * model.l_run
        contact = np.where((wheel_x >= -tol) & (wheel_x <= model.case.model_length + tol), contact, np.nan)
    series = {}
    for point in model.monitors:
        if point.on == "vehicle":
            if not static:
                assert A is not None, "dynamic states come with accelerations"
                series[point.name] = {"displacement": U[:, vehicle] @ point.vehicle_weights,
                                      "acceleration": A[:, vehicle] @ point.vehicle_weights}
            continue
        zero = np.zeros(len(time))
        w = structure[point.w_dof] if point.w_dof >= 0 else -1
        disp = Us[:, w] if w >= 0 else zero
        acc = As[:, w] if (w >= 0 and As is not None) else zero
        series[point.name] = {"displacement": disp, "acceleration": acc,
                              "moment": _moment(point, Us, Vs, As, shapes, element, np.nan_to_num(on_rail),
                                                structure)}
    return Measurements(time, series, contact, wheel_x, surface_crossings(model, series, x_lead, on_rail, static))


def surface_crossings(model: Model, series: dict[str, dict[str, np.ndarray]], x_lead: np.ndarray,
                      contact: np.ndarray, static: bool = False) -> dict[str, np.ndarray]:
    """:func:`crossing_moments` of every monitor in ``series`` on the running surface (the rail, or a deck
    without track) at a node between two elements, the leading axle at ``x_lead``; none under the paper preset
    or for a single instant.  (At a beam end or a joint between decks M = 0: no kink to read.)  Rail monitors
    only where the samples are close enough for the fit: β_r Δx ≤ :data:`CROSSING_BETA_DX`, or
    :data:`STATIC_CROSSING_BETA_DX` for the ``static`` reference; farther apart their peaks stay the steps'."""
    if model.case.paper or len(x_lead) < 2:
        return {}
    limit = STATIC_CROSSING_BETA_DX if static else CROSSING_BETA_DX
    rail = crossings_readable(rail_beta(model.case) * float(np.max(np.diff(x_lead))), limit)
    offset = model.vehicles.offset
    return {p.name: crossing_moments(series[p.name]["moment"], x_lead, offset, contact, p.x) for p in model.monitors
            if p.name in series and len(p.sides) == 2
            and ((p.on == "rail" and rail) or (p.on == "bridge" and model.case.track is None))}


def peak_samples(series: dict[str, np.ndarray], crossings: dict[str, np.ndarray], name: str,
                 quantity: str) -> np.ndarray:
    """The samples the peaks of ``quantity`` at monitor ``name`` are read from: its series, and for the
    moment also its readings where the wheels cross it (``crossings``: :func:`surface_crossings`)."""
    x = series[quantity]
    return np.concatenate([x, crossings[name]]) if quantity == "moment" and name in crossings else x


@njit(cache=True, nogil=True)
def crossing_moments(moment, x_lead, offset, contact, x):
    """The bending moment at the point x [m] of the running surface at each instant a wheel crosses it, from
    ``moment`` (T,) at the two steps either side of the crossing and the next one out on each side [N m], the
    leading axle's position ``x_lead`` (T,; increasing), the wheels' ``offset`` (W,) from it and their contact
    forces ``contact`` (T, W).

    With the wheel at δ = x_h − x, the moment at x is M* + s δ + κ δ² − R (δ)₊: the wheel's force R
    (downward) makes the slope jump by R as it crosses x (the moment's influence line at x has a unit kink
    there, Müller-Breslau), and κ is the curvature the bed's reaction gives it.  M*, s and κ are fitted to
    the four samples by least squares, by their normal equations in ξ = δ/(δ_R − δ_L) (R interpolated to the
    crossing; a line through the two either side where the series has no third).  With Newmark's rule the
    reading is within 2e-4 of Hetényi's P/(4β) on a uniform rail at β Δx = 0.15; with Wilson-θ a stepped state
    blends the wheel's positions over the stretched step, and the reading is high by 0.1–0.3 % at
    β Δx = 0.075 (the default rule's steps) and up to 2.3 % at β Δx = 0.15, where the steps alone are 3–7 %
    low (tests/solver/post/test_crossings.py).  A crossing whose samples reach as far as the next wheel's
    (steps of more than a third to a half of the axles' spacing) is not read: its kink would not be the only
    one.  Returns the readings of the wheels that cross x [N m]."""
    T, W = x_lead.size, offset.size
    out = np.empty(W)
    n = 0
    for h in range(W):
        gap = np.inf  # to the nearest other wheel
        for g in range(W):
            if g != h:
                gap = min(gap, abs(offset[g] - offset[h]))
        j = np.searchsorted(x_lead, x - offset[h])  # the wheel's first sample at or past x
        if j == 0 or j == T:
            continue
        k = j - 1  # the wheel on either side of x at steps k, k + 1
        d0, d1 = x_lead[k] + offset[h] - x, x_lead[k + 1] + offset[h] - x
        R = contact[k, h] + (contact[k + 1, h] - contact[k, h]) * d0 / (d0 - d1)
        scale = d1 - d0
        inner = 0 < k < T - 2
        lo, hi = (k - 1, k + 3) if inner else (k, k + 2)
        if max(x - x_lead[lo] - offset[h], x_lead[hi - 1] + offset[h] - x) >= gap:
            continue
        S = np.zeros((3, 3))
        b = np.zeros(3)
        for i in range(lo, hi):
            xi = (x_lead[i] + offset[h] - x) / scale
            y = moment[i] + R * max(xi * scale, 0.0)
            row = (1.0, xi, xi * xi if inner else 0.0)
            for p in range(3):
                b[p] += row[p] * y
                for q in range(3):
                    S[p, q] += row[p] * row[q]
        if not inner:  # a line through the two samples: κ = 0
            S[2, 2] = 1.0
        det = (S[0, 0] * (S[1, 1] * S[2, 2] - S[1, 2] * S[2, 1]) - S[0, 1] * (S[1, 0] * S[2, 2] - S[1, 2] * S[2, 0])
               + S[0, 2] * (S[1, 0] * S[2, 1] - S[1, 1] * S[2, 0]))
        m = (b[0] * (S[1, 1] * S[2, 2] - S[1, 2] * S[2, 1]) - S[0, 1] * (b[1] * S[2, 2] - S[1, 2] * b[2])
             + S[0, 2] * (b[1] * S[2, 1] - S[1, 1] * b[2])) / det
        if np.isfinite(m):  # (NaN: a wheel off the modelled track)
            out[n] = m
            n += 1
    return out[:n]


def _hertz_contact(model, U, shapes, element, wheel_x, irregularity):
    """R[t, h] of the wheelsets' Hertz springs (module docstring); P_h for bare axle forces."""
    veh = model.vehicles
    r = np.broadcast_to(irregularity(wheel_x)[0], element.shape)
    under = np.sum(shapes[:, :, 0, :] * _gather(U, model.running_dofs[np.maximum(element, 0)]), axis=2)
    under = np.where(element >= 0, under, 0.0)
    sets = veh.wheelset >= 0
    y_w = U[:, model.n_structure + np.maximum(veh.wheelset, 0)]
    delta = np.maximum(veh.delta0[None, :] + y_w - under - r, 0.0)
    return np.where(sets[None, :], 2 * (delta / veh.hertz_G[None, :]) ** 1.5, veh.load[None, :])


def _contact(model, U, V, A, shapes, element, speed, accel, x_lead, irregularity):
    veh = model.vehicles
    r, r1, r2 = (np.ascontiguousarray(np.broadcast_to(q, element.shape), dtype=float)
                 for q in irregularity(x_lead[:, None] + veh.offset[None, :]))
    return _contact_forces(U, V, A, shapes, element, model.running_dofs, model.n_structure, speed, accel,
                           r, r1, r2, veh.load, veh.m_w, veh.k_p, veh.c_p, veh.bogie_y, veh.bogie_theta, veh.arm)


@njit(cache=True, nogil=True)
def _contact_forces(U, V, A, shapes, element, running_dofs, n_s, speed, accel, r, r1, r2,
                    load, m_w, k_p, c_p, bogie_y, bogie_theta, arm):
    """R[t, h] of the module docstring; NaN where the wheel is off the running surface."""
    T, W = element.shape
    R = np.full((T, W), np.nan)
    for t in range(T):
        v = speed[t]
        for h in range(W):
            if element[t, h] < 0:
                continue
            d = running_dofs[element[t, h]]
            Nq = N1q = N2q = Nqd = N1qd = Nqdd = 0.0
            for k in range(4):
                if d[k] >= 0:
                    q, qd, qdd = U[t, d[k]], V[t, d[k]], A[t, d[k]]
                    Nq += shapes[t, h, 0, k] * q
                    N1q += shapes[t, h, 1, k] * q
                    N2q += shapes[t, h, 2, k] * q
                    Nqd += shapes[t, h, 0, k] * qd
                    N1qd += shapes[t, h, 1, k] * qd
                    Nqdd += shapes[t, h, 0, k] * qdd
            y_w = Nq + r[t, h]
            yd_w = Nqd + v * N1q + v * r1[t, h]
            ydd_w = Nqdd + 2 * v * N1qd + v * v * N2q + accel * N1q + v * v * r2[t, h] + accel * r1[t, h]
            y_p = yd_p = 0.0  # a bare axle force hangs from no bogie
            if bogie_y[h] >= 0:
                iy, it = n_s + bogie_y[h], n_s + bogie_theta[h]
                y_p = U[t, iy] + arm[h] * U[t, it]
                yd_p = V[t, iy] + arm[h] * V[t, it]
            R[t, h] = load[h] - m_w[h] * ydd_w - k_p[h] * (y_w - y_p) - c_p[h] * (yd_w - yd_p)
    return R


def _moment(point: MonitorPoint, Us, Vs, As, shapes, element, contact, structure) -> np.ndarray:
    if len(point.sides) == 1:  # a beam end (pinned or free, rotation free): M = −EI w″ = 0 exactly; the
        return np.zeros(Us.shape[0])  # end force would give only round-off (and Wilson-θ's residual)
    sides = []
    for el, row, sign in point.sides:
        own = np.where(el.own >= 0, structure[np.maximum(el.own, 0)], -1)
        f = _gather(Us, own) @ el.K_own[row]
        if Vs is not None:
            f = f + _gather(Vs, own) @ el.C_own[row] + _gather(As, own) @ el.M_own[row]
        if el.partner is not None:
            partner = np.where(el.partner >= 0, structure[np.maximum(el.partner, 0)], -1)
            f = f + _gather(Us, partner) @ el.K_partner[row]
            if Vs is not None:
                f = f + _gather(Vs, partner) @ el.C_partner[row]
        if el.running >= 0:
            f = f - np.sum(np.where(element == el.running, shapes[:, :, 0, row] * contact, 0.0), axis=1)
        sides.append(sign * f)
    return np.mean(sides, axis=0)
