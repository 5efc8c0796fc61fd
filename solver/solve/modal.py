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
from numba import njit

from solver.model import Model
from solver.model.modes import filter_cutoff_hz, rayleigh_coefficients

#: Modes kept: every f_n ≤ this factor × the deck-acceleration band max(30 Hz, 1.5 f1, f3).
MODE_BAND_FACTOR = 4.0
MIN_MODES = 3


#: Up to this ω Δt max(1, 2ζ) the step coefficients sum :data:`SERIES_TERMS` terms of the Taylor series of the
#: impulse response (the terms fall as rᵏ/k!, the sum loses at most a factor eʳ to cancellation); above it they
#: come from the closed form, which would cancel digits at small ω Δt.  Either agrees with the matrix
#: exponential to 1e-13 (ζ ≤ 7; tests/solver/solve/test_modal_path.py).
SERIES_LIMIT = 4.0
SERIES_TERMS = 40


@njit(cache=True, nogil=True)
def _impulse_integrals(omega: float, zeta: float, dt: float) -> tuple[float, float, float, float, float]:
    """(Φ_qq, H, H′, I1, I2) at t = Δt for q̈ + 2ζω q̇ + ω² q = u: Φ_qq the free response to q(0) = 1, H the
    impulse response (H(0) = 0, H′(0) = 1), I1 = ∫₀^Δt H dτ and I2 = ∫₀^Δt (Δt − τ) H dτ (so ω² I1 = 1 − Φ_qq,
    ω² I2 = Δt − H − 2ζω I1)."""
    p, q = 2.0 * zeta * omega * dt, (omega * dt) ** 2
    w2 = omega * omega
    if omega * dt * max(1.0, 2.0 * zeta) <= SERIES_LIMIT:
        # H = Δt Σ c_k/k!, H′ = Σ c_(k+1)/k!, I1 = Δt² Σ c_k/(k+1)!, I2 = Δt³ Σ c_k/(k+2)!, c_k = h_k Δtᵏ⁻¹
        # with h_k the k-th derivative of H at 0: c_0 = 0, c_1 = 1, c_(k+2) = −p c_(k+1) − q c_k
        H = H1 = I1 = I2 = 0.0
        c0, c1 = 0.0, 1.0
        f = 1.0  # 1/k!
        for k in range(SERIES_TERMS):
            H += c0 * f
            H1 += c1 * f
            I1 += c0 * f / (k + 1)
            I2 += c0 * f / ((k + 1) * (k + 2))
            c0, c1 = c1, -p * c1 - q * c0
            f /= k + 1
        I1 *= dt * dt
        return 1.0 - w2 * I1, dt * H, H1, I1, dt ** 3 * I2
    a = 0.5 * p  # ζωΔt; the damped phase ω_d Δt = √x
    x = (1.0 - zeta * zeta) * q
    if abs(x) < 1e-2:  # near critical damping: cos √x and sin √x/√x by their series
        C = 1.0 - x / 2.0 * (1.0 - x / 12.0 * (1.0 - x / 30.0 * (1.0 - x / 56.0 * (1.0 - x / 90.0))))
        S = 1.0 - x / 6.0 * (1.0 - x / 20.0 * (1.0 - x / 42.0 * (1.0 - x / 72.0 * (1.0 - x / 110.0))))
        EC, ES = math.exp(-a) * C, math.exp(-a) * S
    elif x > 0.0:  # underdamped
        s = math.sqrt(x)
        EC, ES = math.exp(-a) * math.cos(s), math.exp(-a) * math.sin(s) / s
    else:  # overdamped: e^(−a) cosh s, e^(−a) sinh s / s without overflow (s < a)
        s = math.sqrt(-x)
        EC = 0.5 * (math.exp(s - a) + math.exp(-s - a))
        ES = 0.5 * (math.exp(s - a) - math.exp(-s - a)) / s
    H = dt * ES
    Pqq = EC + a * ES
    I1 = (1.0 - Pqq) / w2
    return Pqq, H, EC - a * ES, I1, (dt - H - 2.0 * zeta * omega * I1) / w2


@njit(cache=True, nogil=True)
def step_coefficients(omega: np.ndarray, zeta: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, c_a, c_b) per mode with z_(k+1) = Φ z_k + c_a u_k + c_b u_(k+1), z = [q, q̇]: the exact response over
    a step Δt [s] of q̈ + 2ζω q̇ + ω² q = u to u linear over the step (the matrix exponential of the augmented
    system [q, q̇, u, u̇], in closed form): with :func:`_impulse_integrals`,
    Φ = [[Φ_qq, H], [−ω² H, H′]], c_b = [I2, I1]/Δt, c_a = [I1, H] − c_b."""
    N = omega.size
    Phi, ca, cb = np.empty((N, 2, 2)), np.empty((N, 2)), np.empty((N, 2))
    for n in range(N):
        Pqq, H, H1, I1, I2 = _impulse_integrals(omega[n], zeta[n], dt)
        Phi[n, 0, 0], Phi[n, 0, 1], Phi[n, 1, 0], Phi[n, 1, 1] = Pqq, H, -omega[n] * omega[n] * H, H1
        cb[n, 0], cb[n, 1] = I2 / dt, I1 / dt
        ca[n, 0], ca[n, 1] = I1 - cb[n, 0], H - cb[n, 1]
    return Phi, ca, cb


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
        return step_coefficients(self.omega, self.zeta, dt)


@njit(cache=True, nogil=True)
def _march_span(n_samples, dt, v, offset, load, start, L, EI, inv_mass, omega, zeta, Phi, ca, cb, a_mon,
                disp, moment, accel):
    """Fill disp, moment, accel (n_monitors, n_samples) at t_k = kΔt; ``offset`` sorted, leading axle first.

    Axle by axle over the steps it is on the span: the quasi-static influence lines into disp and moment and
    the modal forces Σ_h P_h φ_n(x_h) (sin nθ by the Chebyshev recurrence from sin θ and cos θ, θ = πx/L
    advancing by δ = πvΔt/L a step: sin(θ₀ + mδ) = sin θ₀ cos mδ + cos θ₀ sin mδ from a table of mδ); then
    step by step the exact stepping of every mode (the modes side by side: independent recurrences, each
    computed as alone); then the modes' dynamic parts into the monitors."""
    N = omega.size
    J = a_mon.size
    delta = math.pi * v * dt / L
    m_max = int(L / (v * dt)) + 2  # steps an axle spends on the span, at most
    cos_m, sin_m = np.empty(m_max), np.empty(m_max)
    for m in range(m_max):
        cos_m[m], sin_m[m] = math.cos(m * delta), math.sin(m * delta)
    force = np.zeros((N, n_samples))
    for h in range(offset.size):
        P = load[h]
        k = max(0, int(math.floor((start - offset[h]) / (v * dt))) - 1)  # just before the axle reaches x = 0
        while k > 0 and v * ((k - 1) * dt) + offset[h] - start >= 0.0:
            k -= 1
        while k < n_samples and v * (k * dt) + offset[h] - start < 0.0:
            k += 1
        theta0 = math.pi * (v * (k * dt) + offset[h] - start) / L
        s0, c0 = math.sin(theta0), math.cos(theta0)
        for m in range(m_max):
            if k + m >= n_samples:
                break
            x = v * ((k + m) * dt) + offset[h] - start
            if x > L:
                break
            s1 = s0 * cos_m[m] + c0 * sin_m[m]
            c1 = c0 * cos_m[m] - s0 * sin_m[m]
            s_prev, s_cur = 0.0, s1
            for n in range(N):
                force[n, k + m] += P * s_cur
                s_prev, s_cur = s_cur, 2.0 * c1 * s_cur - s_prev
            for j in range(J):  # quasi-static influence lines of the simply supported span
                a = a_mon[j]
                if x <= a:
                    b = L - a
                    disp[j, k + m] += P * b * x * (L * L - b * b - x * x) / (6.0 * L * EI)
                    moment[j, k + m] += P * x * b / L
                else:
                    b = L - x
                    disp[j, k + m] += P * b * a * (L * L - b * b - a * a) / (6.0 * L * EI)
                    moment[j, k + m] += P * a * b / L
    dyn = np.empty((N, n_samples))  # q_n − u_n/ω_n²: the mode's part beyond its quasi-static one
    qdd = np.empty((N, n_samples))
    w2 = omega * omega
    damping = 2.0 * zeta * omega
    q, qd, u_prev = np.zeros(N), np.zeros(N), np.zeros(N)
    for k in range(n_samples):  # the modes side by side: N independent recurrences keep the core busy
        for n in range(N):
            u = force[n, k] * inv_mass
            if k > 0:
                q[n], qd[n] = (Phi[n, 0, 0] * q[n] + Phi[n, 0, 1] * qd[n] + ca[n, 0] * u_prev[n] + cb[n, 0] * u,
                               Phi[n, 1, 0] * q[n] + Phi[n, 1, 1] * qd[n] + ca[n, 1] * u_prev[n] + cb[n, 1] * u)
            dyn[n, k] = q[n] - u / w2[n]
            qdd[n, k] = u - damping[n] * qd[n] - w2[n] * q[n]
            u_prev[n] = u
    phi, bending = np.empty(N), np.empty(N)
    for j in range(J):
        for n in range(N):
            kn = (n + 1) * math.pi / L
            phi[n] = math.sin((n + 1) * math.pi * a_mon[j] / L)
            bending[n] = EI * kn * kn * phi[n]
        for k in range(n_samples):
            for n in range(N):
                disp[j, k] += phi[n] * dyn[n, k]
                moment[j, k] += bending[n] * dyn[n, k]
                accel[j, k] += phi[n] * qdd[n, k]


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
        disp, moment, accel = (np.zeros((len(points), n_samples)) for _ in range(3))
        _march_span(n_samples, dt, speed, offset, load, span.start, span.L, span.EI, 1.0 / span.modal_mass,
                    span.omega, span.zeta, Phi, ca, cb, a_mon, disp, moment, accel)
        for j, p in enumerate(points):
            out[p.name] = {"displacement": disp[j], "acceleration": accel[j], "moment": moment[j]}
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


def static_series_modal(model: Model, x_lead: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """Per bridge monitor the static ``{"displacement", "moment"}`` from the influence lines of the simply
    supported spans (exact, as the finite elements are at their nodes), with the leading axle at ``x_lead`` [m]."""
    n_pos = x_lead.size
    veh = model.vehicles
    series = {}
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
        series[p.name] = {"displacement": w, "moment": M}
    return series
