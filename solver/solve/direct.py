"""The direct solution path: eq. (1) assembled in full at every step.

At each step the global time-dependent matrices M(t), C(t), K(t) and load
F(t) of eq. (1) are assembled as sparse matrices — the constant structural
and vehicle blocks plus, for every wheel on the running surface, the terms
of eqs. 12–14 (M_rr2, C_rr1, K_rr2), 21–24 (K_vr, K_rv, C_vr, C_rv) and
26–28 (F_v, F_r) — and the effective system of the step rule is solved by a
sparse direct solver.  It is plain on purpose: it is the reference that the
Woodbury path (:mod:`solver.solve.woodbury`) must reproduce.

Global DOF order: the structure DOFs (:mod:`solver.model`) then the vehicle DOFs.

With Hertz contact (:mod:`solver.solve.contact`) M, C and K are the constant blocks alone and the load
F(u) = Σ_h e_w,h P_h − s_h R_h(s_h·u) is nonlinear (s_h: +1 at the wheelset, −N_h on the rail under it);
each step's effective system is solved by Newton's method, J = K + c0 M + c1 C + Σ_h k_h s_h s_hᵀ with
k_h = dR_h/dδ_h, until no force changes by more than 1e-10 of the largest P_h.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from solver.model import Model
from solver.model.irregularity import Irregularity, smooth
from solver.model.kinematics import Motion, wheel_shapes
from solver.solve.contact import MAX_ITERATIONS, TOLERANCE, contact_rows, hertz_force, hertz_stiffness, initial_state
from solver.solve.integrators import StepRule, advance
from solver.solve.states import StateHistory

if TYPE_CHECKING:
    import scipy.sparse as sp


def assemble_system(model: Model, x_lead: float, speed: float, accel: float, irregularity: Irregularity = smooth):
    """(M, C, K, F) of eq. (1) with the leading axle at ``x_lead`` [m], speed [m/s], acceleration [m/s²]."""
    import scipy.sparse as sp  # here, not at import: the modal path needs no scipy

    M, C, K = _constant_blocks(model)
    veh = model.vehicles
    W = veh.n_wheels
    shapes = np.zeros((W, 3, 4))
    element = np.zeros(W, dtype=np.int64)
    wheel_shapes(x_lead, model.running_offset, model.l_run, model.running_dofs.shape[0], shapes, element)
    r, r1, r2 = irregularity(x_lead + veh.offset)
    F = np.zeros(model.n_dof)
    trip: dict[str, tuple[list, list, list]] = {"M": ([], [], []), "C": ([], [], []), "K": ([], [], [])}

    def add(kind, rows, cols, block):
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
        keep = (rr >= 0) & (cc >= 0)
        for column, values in zip(trip[kind], (rr[keep], cc[keep], np.asarray(block)[keep])):
            column.append(values)

    n_s = model.n_structure
    for h in np.flatnonzero(element >= 0):
        N, N1, N2 = shapes[h]
        d = model.running_dofs[element[h]]
        mw, kp, cp, P = veh.m_w[h], veh.k_p[h], veh.c_p[h], veh.load[h]
        add("M", d, d, mw * np.outer(N, N))
        add("C", d, d, cp * np.outer(N, N) + 2 * mw * speed * np.outer(N, N1))
        add("K", d, d, kp * np.outer(N, N) + (cp * speed + mw * accel) * np.outer(N, N1)
            + mw * speed**2 * np.outer(N, N2))
        F[d[d >= 0]] += (P - kp * r[h] - (cp * speed + mw * accel) * r1[h] - mw * speed**2 * r2[h]) * N[d >= 0]
        if veh.bogie_y[h] < 0:
            continue
        bogie = n_s + np.array([veh.bogie_y[h], veh.bogie_theta[h]])
        b = np.array([1.0, veh.arm[h]])  # the wheel's point on the bogie: y_t + arm·θ_t
        add("K", bogie, d, -np.outer(b, kp * N + cp * speed * N1))
        add("C", bogie, d, -np.outer(b, cp * N))
        add("K", d, bogie, -kp * np.outer(N, b))
        add("C", d, bogie, -cp * np.outer(N, b))
        F[bogie] += b * (kp * r[h] + cp * speed * r1[h])

    def total(base, kind):
        rows, cols, vals = trip[kind]
        if not rows:
            return base
        extra = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=base.shape)
        return (base + extra).tocsc()

    return total(M, "M"), total(C, "C"), total(K, "K"), F


def _constant_blocks(model: Model):
    """The constant parts of M, C, K of eq. (1): structure and vehicle blocks on the diagonal."""
    import scipy.sparse as sp  # here, not at import: the modal path needs no scipy

    veh = model.vehicles

    def blocks():
        return tuple(sp.block_diag([S, sp.csr_matrix(V)], format="csc") if veh.n_dof else S.tocsc()
                     for S, V in ((model.M_s, veh.M), (model.C_s, veh.C), (model.K_s, veh.K)))

    return model.cached("direct_blocks", blocks)


def initial_acceleration(model: Model, motion: Motion, irregularity: Irregularity = smooth) -> np.ndarray:
    """ü(0) from M(0) ü = F(0), the system at rest (u = u̇ = 0) with the leading axle at x = 0."""
    import scipy.sparse.linalg as spla  # here, not at import: the modal path needs no scipy

    M, _, _, F = assemble_system(model, 0.0, motion.v0, motion.a, irregularity)
    if not np.any(F):
        return np.zeros(model.n_dof)
    return spla.spsolve(M.tocsc(), F)


def march_direct(model: Model, motion: Motion, rule: StepRule, n_steps: int,
                  irregularity: Irregularity = smooth, pre_steps: int = 0) -> StateHistory:
    """Integrate eq. (1) over ``n_steps`` steps of ``rule.dt``, assembling and solving it at every step (after
    ``pre_steps`` steps of pre-roll, which the history leaves out)."""
    import scipy.sparse.linalg as spla  # here, not at import: the modal path needs no scipy

    if model.case.hertz:
        return _march_direct_hertz(model, motion, rule, n_steps, irregularity, pre_steps)
    c = rule.coefficients
    c0, c1, c2, c3, c4, c5 = c[4:]
    n = model.n_dof
    t0 = -pre_steps * rule.dt
    history = StateHistory.empty(pre_steps + n_steps, n, rule.dt)
    u, v, a = rigid_start(model, motion, irregularity, t0)
    history.record(0, u, v, a)
    for k in range(pre_steps + n_steps):
        t_eq = t0 + (k + rule.tau) * rule.dt
        M, C, K, F = assemble_system(model, motion.position(t_eq), motion.speed(t_eq), motion.a, irregularity)
        rhs = F + M @ (c0 * u + c2 * v + c4 * a) + C @ (c1 * u + c3 * v + c5 * a)
        advance(c, u, v, a, spla.spsolve((K + c0 * M + c1 * C).tocsc(), rhs))
        history.record(k + 1, u, v, a)
    return history.after(pre_steps)


def rigid_start(model: Model, motion: Motion, irregularity: Irregularity, t0: float):
    """(u, u̇, ü) at ``t0`` with rigid contact: under the paper preset at rest with ü(0) of
    :func:`initial_acceleration` (the paper's start), otherwise the static equilibrium moving with the train
    (:func:`solver.solve.contact.initial_state`)."""
    if model.case.paper:
        n = model.n_dof
        return np.zeros(n), np.zeros(n), initial_acceleration(model, motion, irregularity)
    return initial_state(model, motion, irregularity, t0)


def _march_direct_hertz(model: Model, motion: Motion, rule: StepRule, n_steps: int,
                        irregularity: Irregularity, pre_steps: int) -> StateHistory:
    """:func:`march_direct` with Hertz contact (module docstring): Newton on the whole system every step."""
    import scipy.sparse.linalg as spla  # here, not at import: the modal path needs no scipy

    c = rule.coefficients
    c0, c1, c2, c3, c4, c5 = c[4:]
    M, C, K = _constant_blocks(model)
    A = (K + c0 * M + c1 * C).tocsc()
    veh = model.vehicles
    n, n_s, W = model.n_dof, model.n_structure, veh.n_wheels
    sets = veh.wheelset >= 0
    G, delta0 = veh.hertz_G, veh.delta0
    history = StateHistory.empty(pre_steps + n_steps, n, rule.dt)
    t0 = -pre_steps * rule.dt
    u, v, a = initial_state(model, motion, irregularity, t0)
    history.record(0, u, v, a)
    shapes, element = np.zeros((W, 3, 4)), np.zeros(W, dtype=np.int64)
    tol = TOLERANCE * veh.load.max()
    x = u
    for k in range(pre_steps + n_steps):
        t_eq = t0 + (k + rule.tau) * rule.dt
        x_lead = motion.position(t_eq)
        wheel_shapes(x_lead, model.running_offset, model.l_run, model.running_dofs.shape[0], shapes, element)
        r = irregularity(x_lead + veh.offset)[0]
        S = contact_rows(model, shapes, element)
        F0 = np.zeros(n)  # bare axle forces on the rail, P_h on every wheelset
        for h in np.flatnonzero(element >= 0):
            if not sets[h]:
                d = model.running_dofs[element[h]]
                F0[d[d >= 0]] += veh.load[h] * shapes[h, 0][d >= 0]
        F0[n_s + veh.wheelset[sets]] += veh.load[sets]
        rhs = F0 + M @ (c0 * u + c2 * v + c4 * a) + C @ (c1 * u + c3 * v + c5 * a)
        x = x.copy()  # from the last step's solution
        R, k_h = _hertz(delta0 + S @ x - r, G, sets)
        for _ in range(MAX_ITERATIONS):
            x = x + spla.spsolve(A + _contact_stiffness(S, k_h), rhs - S.T @ R - A @ x)
            R_new, k_h = _hertz(delta0 + S @ x - r, G, sets)
            change = np.max(np.abs(R_new - R), initial=0.0)
            R = R_new
            if change <= tol:
                break
        else:
            raise RuntimeError(f"Hertz contact: Newton did not converge at step {k}")
        advance(c, u, v, a, x)
        history.record(k + 1, u, v, a)
    return history.after(pre_steps)


def _contact_stiffness(S: sp.csr_matrix, k_h: np.ndarray) -> sp.csc_matrix:
    """Σ_h k_h s_h s_hᵀ (the tangent of the contact forces; each s_h has at most five entries)."""
    import scipy.sparse as sp  # here, not at import: the modal path needs no scipy

    rows, cols, vals = [], [], []
    for h in np.flatnonzero(k_h):
        span = slice(S.indptr[h], S.indptr[h + 1])
        dofs, s_h = S.indices[span], S.data[span]
        rr, cc = np.meshgrid(dofs, dofs, indexing="ij")
        rows.append(rr.ravel())
        cols.append(cc.ravel())
        vals.append((k_h[h] * np.outer(s_h, s_h)).ravel())
    n = S.shape[1]
    if not rows:
        return sp.csc_matrix((n, n))
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsc()


def _hertz(delta: np.ndarray, G: np.ndarray, sets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R_h, dR_h/dδ_h) of every wheel at compressions ``delta`` (zero where a wheel has no wheelset DOF)."""
    R = np.array([hertz_force(dl, g) if s else 0.0 for dl, g, s in zip(delta, G, sets)])
    k = np.array([hertz_stiffness(dl, g) if s else 0.0 for dl, g, s in zip(delta, G, sets)])
    return R, k
