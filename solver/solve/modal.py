"""Modal fast path: moving forces on simply supported decks without track.

Units: SI (m, kg, s, N); speeds in m/s.

A simply supported Bernoulli–Euler span of length L, bending stiffness EI and
mass m per length has the exact modes φ_n(x) = sin(nπx/L),
ω_n = (nπ/L)² √(EI/m), modal mass m_n = mL/2.  Moving forces P_h at
x_h(t) = v t + o_h drive each mode (Frýba, *Vibration of solids and
structures under moving loads*, ch. 1):

    q̈_n + 2ζ_n ω_n q̇_n + ω_n² q_n = u_n(t),   u_n = Σ_h P_h φ_n(x_h) / m_n   (axles on the span)

with ζ_n = α/(2ω_n) + βω_n/2 from the deck's Rayleigh coefficients (eq. 20,
the same α, β as the finite-element model).  Each mode is stepped *exactly*
for a force linear over each time step (the augmented matrix exponential of
[q, q̇, u, u̇]; no period error, no numerical damping, any Δt), so the time
step only sets how finely the peaks are sampled.

Mode-acceleration (static correction): the deflection and the bending moment
M = −EI w″ at a monitor x = a are the exact quasi-static ones from the
influence lines plus the dynamic part of the first N modes,

    w(a, t) = Σ_h P_h G_w(a, x_h) + Σ_n φ_n(a) (q_n − u_n/ω_n²)
    M(a, t) = Σ_h P_h G_M(a, x_h) + Σ_n EI (nπ/L)² φ_n(a) (q_n − u_n/ω_n²)
    ẅ(a, t) = Σ_n φ_n(a) q̈_n,

so truncation leaves out only the dynamic response of modes above
f_N; N takes every mode with f_n ≤ :data:`MODE_BAND_FACTOR` × max(30 Hz, 1.5 f1, f3)
(at least :data:`MIN_MODES`).

Where the path applies (:func:`solver.case.modal_path_problem` returns None): no track, every
bridge a single simply supported span (decks in series without track are
independent), a train of bare moving forces (no vehicle DOFs) at constant
speed.  Chosen by ``analysis.solution``: ``finite_element`` (the default),
``modal`` (refused where it does not apply) or ``auto`` (modal where it applies).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numba import njit

from solver.model import Model
from solver.model.modes import filter_cutoff_hz, rayleigh_coefficients

#: Modes kept: every f_n ≤ this factor × the deck-acceleration band max(30 Hz, 1.5 f1, f3).
MODE_BAND_FACTOR = 4.0
MIN_MODES = 3


def _step_coefficients(omega: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, c_a, c_b) with z_{k+1} = Φ z_k + c_a u_k + c_b u_{k+1}, z = [q, q̇], exact for u linear over Δt."""
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 0], A[1, 1], A[1, 2] = -omega * omega, -2 * zeta * omega, 1.0
    A[2, 3] = 1.0
    E = scipy.linalg.expm(A * dt)
    g0, g1 = E[:2, 2], E[:2, 3] / dt  # response to u = 1 and to u = τ/Δt over the step
    return E[:2, :2], g0 - g1, g1


class SpanModes:
    """The modal data of one simply supported bridge of the model."""

    def __init__(self, model: Model, bridge: int):
        case = model.case
        b = case.bridges[bridge]
        self.start = case.bridge_starts[bridge]
        self.L, self.EI, self.m = b.length, b.E * b.I, b.mass_per_length
        fe_omega = model.modes[bridge].omega
        band = filter_cutoff_hz(fe_omega / (2 * np.pi))
        base = (math.pi / self.L) ** 2 * math.sqrt(self.EI / self.m)
        n_modes = max(MIN_MODES, int(math.floor(math.sqrt(MODE_BAND_FACTOR * band * 2 * math.pi / base))))
        self.n = np.arange(1, n_modes + 1)
        self.omega = base * self.n ** 2
        alpha, beta = rayleigh_coefficients(b.damping_ratio, fe_omega)
        self.zeta = alpha / (2 * self.omega) + beta * self.omega / 2
        self.modal_mass = self.m * self.L / 2

    def coefficients(self, dt: float):
        steps = [_step_coefficients(w, z, dt) for w, z in zip(self.omega, self.zeta)]
        return (np.array([s[0] for s in steps]), np.array([s[1] for s in steps]), np.array([s[2] for s in steps]))


@njit(cache=True)
def _march_span(n_samples, dt, v, offset, load, start, L, EI, inv_mass, omega, zeta, Phi, ca, cb, a_mon,
                disp, moment, accel):
    """Fill disp, moment, accel (n_samples, n_monitors) at t_k = kΔt; ``offset`` sorted, leading axle first."""
    N = omega.size
    J = a_mon.size
    phi_a = np.empty((J, N))
    for j in range(J):
        for n in range(N):
            phi_a[j, n] = math.sin((n + 1) * math.pi * a_mon[j] / L)
    u = np.zeros(N)
    u_prev = np.zeros(N)
    q = np.zeros(N)
    qd = np.zeros(N)
    W = offset.size
    lo = 0  # first axle not yet off the span's end
    hi = 0  # first axle not yet on the span
    for k in range(n_samples):
        t = k * dt
        while hi < W and v * t + offset[hi] - start >= 0.0:
            hi += 1
        while lo < hi and v * t + offset[lo] - start > L:
            lo += 1
        u[:] = 0.0
        for j in range(J):
            disp[k, j] = 0.0
            moment[k, j] = 0.0
        for h in range(lo, hi):
            x = v * t + offset[h] - start
            P = load[h]
            theta = math.pi * x / L
            s1, c1 = math.sin(theta), math.cos(theta)
            s_prev, s_cur = 0.0, s1
            for n in range(N):
                u[n] += P * s_cur
                s_prev, s_cur = s_cur, 2.0 * c1 * s_cur - s_prev
            for j in range(J):  # quasi-static influence lines of the simply supported span
                a = a_mon[j]
                if x <= a:
                    b = L - a
                    disp[k, j] += P * b * x * (L * L - b * b - x * x) / (6.0 * L * EI)
                    moment[k, j] += P * x * b / L
                else:
                    b = L - x
                    disp[k, j] += P * b * a * (L * L - b * b - a * a) / (6.0 * L * EI)
                    moment[k, j] += P * a * b / L
        for n in range(N):
            u[n] *= inv_mass
            if k > 0:
                q_new = Phi[n, 0, 0] * q[n] + Phi[n, 0, 1] * qd[n] + ca[n, 0] * u_prev[n] + cb[n, 0] * u[n]
                qd[n] = Phi[n, 1, 0] * q[n] + Phi[n, 1, 1] * qd[n] + ca[n, 1] * u_prev[n] + cb[n, 1] * u[n]
                q[n] = q_new
            w2 = omega[n] * omega[n]
            dyn = q[n] - u[n] / w2
            qdd = u[n] - 2.0 * zeta[n] * omega[n] * qd[n] - w2 * q[n]
            kn = (n + 1) * math.pi / L
            for j in range(J):
                disp[k, j] += phi_a[j, n] * dyn
                moment[k, j] += EI * kn * kn * phi_a[j, n] * dyn
                accel[k, j] += phi_a[j, n] * qdd
            u_prev[n] = u[n]


def modal_series(model: Model, speed: float, dt: float, n_samples: int) -> dict[str, dict[str, np.ndarray]]:
    """Per bridge monitor ``{"displacement", "moment", "acceleration"}`` at t_k = kΔt, k < ``n_samples``."""
    veh = model.vehicles
    order = np.argsort(-veh.offset, kind="stable")
    offset, load = np.ascontiguousarray(veh.offset[order]), np.ascontiguousarray(veh.load[order])
    out = {}
    for bridge in range(len(model.case.bridges)):
        points = [p for p in model.monitors if p.on == "bridge" and p.bridge == bridge]
        if not points:
            continue
        span = model.cached(f"modal_span_{bridge}", lambda bridge=bridge: SpanModes(model, bridge))
        Phi, ca, cb = span.coefficients(dt)
        a_mon = np.array([p.x - span.start for p in points])
        disp, moment, accel = (np.zeros((n_samples, len(points))) for _ in range(3))
        _march_span(n_samples, dt, speed, offset, load, span.start, span.L, span.EI, 1.0 / span.modal_mass,
                    span.omega, span.zeta, Phi, ca, cb, a_mon, disp, moment, accel)
        for j, p in enumerate(points):
            out[p.name] = {"displacement": disp[:, j], "acceleration": accel[:, j], "moment": moment[:, j]}
    return out


def influence_lines(L: float, EI: float, a: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deflection [m/N] and bending moment [m] at x = a of a simply supported span under a unit force at ``x``
    (0 ≤ x ≤ L; zero off the span)."""
    x = np.asarray(x, dtype=float)
    on = (x >= 0) & (x <= L)
    left = x <= a  # the force left of the monitor
    b = np.where(left, L - a, L - x)
    c = np.where(left, x, a)  # the distances of the force and of the monitor from their own ends
    w = b * c * (L * L - b * b - c * c) / (6 * L * EI)
    M = c * b / L
    return np.where(on, w, 0.0), np.where(on, M, 0.0)


def static_reference_modal(model: Model) -> dict:
    """:func:`solver.sweep.static_reference` from the influence lines of the simply supported spans (exact, as
    the finite elements are at their nodes), on the same grid of train positions (Δx = l/10)."""
    dx = model.l / 10
    n_pos = int(math.ceil(model.passage_length / dx - 1e-9)) + 1
    x_lead = np.arange(n_pos) * dx
    veh = model.vehicles
    monitors = {}
    for p in model.monitors:
        case = model.case
        b = case.bridges[p.bridge]
        start = case.bridge_starts[p.bridge]
        w = np.zeros(n_pos)
        M = np.zeros(n_pos)
        for o, P in zip(veh.offset, veh.load):
            gw, gm = influence_lines(b.length, b.E * b.I, p.x - start, x_lead + o - start)
            w += P * gw
            M += P * gm
        monitors[p.name] = {"displacement": {"static_max": float(w.max()), "static_min": float(w.min())},
                            "moment": {"static_max": float(M.max()), "static_min": float(M.min())}}
    return {"positions": n_pos, "dx": dx, "monitors": monitors}
