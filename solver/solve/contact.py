"""Hertz contact shared by both solution paths: the force law, the initial state and the Newton tolerance.

Per wheelset h (two wheels on the modelled rail, which stands for both rails), compression positive:

    δ_h = δ0_h + y_w,h − N_h q − r_h,      R_h = 2 (δ_h₊ / G)^{3/2},      dR_h/dδ_h = 3 δ_h₊^{1/2} / G^{3/2}

with δ0_h = G (P_h/2)^{2/3} the static compression of one wheel under P_h/2 (so R_h = P_h at δ_h = δ0_h),
G = 4.57 R_w^−0.149 × 10⁻⁸ m/N^{2/3} (:func:`solver.case.size.hertz_constant`), y_w,h the wheelset DOF,
N_h q the rail's deflection under the wheel (zero off the running surface: rigid ground) and r_h the
irregularity (both downward positive).  The rail takes N_hᵀ R_h, the wheelset P_h − R_h (the vehicle DOFs
are measured from their equilibrium on a rigid rail).

The passage starts from the static equilibrium of its initial position (:func:`initial_state`): the vehicles
are statically determinate, so every wheelset carries exactly P_h; the structure's deflection is
K_s⁻¹ Σ N_hᵀ P_h, each wheelset sits at y_w = N_h q + r_h, the bogies and car bodies follow from the
vehicle's stiffness with the wheelsets held there.  Velocities and accelerations are those of this
quasi-static state moving with the train.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from solver.model import Model
from solver.model.irregularity import Irregularity, smooth
from solver.model.kinematics import Motion, wheel_shapes

if TYPE_CHECKING:
    import scipy.sparse as sp

#: Newton iterations stop when no contact force changes by more than TOLERANCE × the largest P_h.
TOLERANCE = 1e-10
MAX_ITERATIONS = 60


@njit(cache=True)
def hertz_force(delta: float, G: float) -> float:
    """R = 2 (δ₊/G)^{3/2} of a wheelset [N] at compression δ [m]."""
    return 2.0 * (delta / G) ** 1.5 if delta > 0.0 else 0.0


@njit(cache=True)
def hertz_stiffness(delta: float, G: float) -> float:
    """dR/dδ = 3 δ₊^{1/2} / G^{3/2} of a wheelset [N/m]."""
    return 3.0 * np.sqrt(delta) / G ** 1.5 if delta > 0.0 else 0.0


def _static_structure(model: Model, x_lead: float, irregularity: Irregularity) -> tuple[np.ndarray, np.ndarray]:
    """Static deflection of the structure under every wheel's P_h with the leading axle at ``x_lead``, and
    the wheelsets' positions y_w = N q + r (one per wheel)."""
    import scipy.sparse.linalg as spla  # here, not at import: the modal path needs no scipy

    veh = model.vehicles
    W = veh.n_wheels
    shapes, element = np.zeros((W, 3, 4)), np.zeros(W, dtype=np.int64)
    wheel_shapes(x_lead, model.running_offset, model.l_run, model.running_dofs.shape[0], shapes, element)
    F = np.zeros(model.n_structure)
    for h in np.flatnonzero(element >= 0):
        d = model.running_dofs[element[h]]
        F[d[d >= 0]] += veh.load[h] * shapes[h, 0][d >= 0]
    factor = model.cached("static_factor", lambda: spla.factorized(model.K_s.tocsc()))
    q = factor(F)
    y = irregularity(x_lead + veh.offset)[0] + np.array([_under(q, model.running_dofs, shapes[h, 0], element[h])
                                                        for h in range(W)])
    return q, y


def _under(q: np.ndarray, running_dofs: np.ndarray, N: np.ndarray, element: int) -> float:
    """N q: the rail's deflection under a wheel on running element ``element`` (0 off the running surface)."""
    if element < 0:
        return 0.0
    d = running_dofs[element]
    return float(N[d >= 0] @ q[d[d >= 0]])


def _static_state(model: Model, x_lead: float, irregularity: Irregularity) -> np.ndarray:
    """u of every DOF in the static equilibrium with the leading axle at ``x_lead`` (module docstring)."""
    veh = model.vehicles
    q, y = _static_structure(model, x_lead, irregularity)
    u = np.zeros(model.n_dof)
    u[:model.n_structure] = q
    sets = np.flatnonzero(veh.wheelset >= 0)
    if sets.size:
        w = veh.wheelset[sets]
        others = np.setdiff1d(np.arange(veh.n_dof), w)
        K = veh.K
        u_v = np.zeros(veh.n_dof)
        u_v[w] = y[sets]
        u_v[others] = np.linalg.solve(K[np.ix_(others, others)], -K[np.ix_(others, w)] @ y[sets])
        u[model.n_structure:] = u_v
    elif veh.n_dof:  # rigid contact: the wheels at y, the bogies on the primary springs, K_v u_v = Σ b_h k_p y_h
        f = np.zeros(veh.n_dof)
        sprung = np.flatnonzero(veh.bogie_y >= 0)
        np.add.at(f, veh.bogie_y[sprung], veh.k_p[sprung] * y[sprung])
        np.add.at(f, veh.bogie_theta[sprung], veh.arm[sprung] * veh.k_p[sprung] * y[sprung])
        u[model.n_structure:] = np.linalg.solve(veh.K, f)
    return u


def initial_state(model: Model, motion: Motion, irregularity: Irregularity = smooth, t0: float = 0.0):
    """(u, u̇, ü) at ``t0`` [s]: the static equilibrium of the train's position then, moving with the train
    (differences over the position: u̇ = v ∂u/∂x, ü = v² ∂²u/∂x² + a ∂u/∂x), with Hertz contact the
    vehicles' accelerations from their equations of motion.  With rigid contact the wheels sit on the rail and
    the vehicles on their primary springs over them."""
    dx = 1e-2 * model.l_run
    x0, speed = motion.position(t0), motion.speed(t0)
    u = _static_state(model, x0, irregularity)
    if model.running_start < 0:  # on the rail's continuation: central differences
        ahead, behind = (_static_state(model, x0 + s, irregularity) for s in (dx, -dx))
        slope, curvature = (ahead - behind) / (2 * dx), (ahead - 2 * u + behind) / (dx * dx)
    else:  # the leading wheel comes onto the running surface at x = 0 (a kink): from behind
        behind, further = (_static_state(model, x0 - s, irregularity) for s in (dx, 2 * dx))
        slope, curvature = (u - behind) / dx, (u - 2 * behind + further) / (dx * dx)
    v, a = speed * slope, speed ** 2 * curvature + motion.a * slope
    n_s, veh = model.n_structure, model.vehicles
    if veh.n_dof and model.case.hertz:  # the vehicles from their equations of motion (R_h = P_h)
        a[n_s:] = np.linalg.solve(veh.M, -(veh.C @ v[n_s:]) - veh.K @ u[n_s:])
    return u, v, a


def contact_rows(model: Model, shapes: np.ndarray, element: np.ndarray) -> sp.csr_matrix:
    """(W, n_dof) rows s_h with δ_h = δ0_h + s_h·u − r_h: +1 at the wheelset, −N_h on the rail under it
    (zero rows for bare axle forces)."""
    import scipy.sparse as sp  # here, not at import: the modal path needs no scipy

    veh = model.vehicles
    rows, cols, vals = [], [], []
    for h in np.flatnonzero(veh.wheelset >= 0):
        rows.append(h)
        cols.append(model.n_structure + veh.wheelset[h])
        vals.append(1.0)
        if element[h] >= 0:
            d = model.running_dofs[element[h]]
            for k in np.flatnonzero(d >= 0):
                rows.append(h)
                cols.append(d[k])
                vals.append(-shapes[h, 0, k])
    return sp.csr_matrix((vals, (rows, cols)), shape=(veh.n_wheels, model.n_dof))
