"""Vehicles crossing a simply supported beam by modal superposition (a reference for the FE solver).

Written from the mechanics alone: it shares no code with :mod:`solver`.

Beam
    Simply supported Bernoulli–Euler beam, span L [m], EI [N m²], m̄ [kg/m],
    deflection w(x, t) = Σ_n q_n(t) φ_n(x), φ_n = sin(nπx/L), n = 1..N
    (modal mass m̄L/2, ω_n = (nπ/L)²√(EI/m̄)), Rayleigh damping
    C = αM + βK from ω₁, ω₂ (ζ at both), i.e. ζ_n = α/(2ω_n) + βω_n/2.

Vehicles
    Rigid bodies (DOF z: heave and pitch, mass matrix M_z diagonal) linked
    by linear spring–dashpots to each other and to the wheels.  A spring of
    stiffness k between two points stretches by e = bᵀ[z; y_w] (b holds the
    kinematic weights: heave 1, pitch = lever arm, point at x_c + s moves
    y + s·θ), so it adds k·bbᵀ to K (and c·bbᵀ to C) over [z; y_w].  Wheels
    (mass m_w) follow the beam: y_w = w(x_w, t) while on it, 0 on the rigid
    ground before and after it.  Everything is measured from the static
    equilibrium on rigid ground; the wheel loads P are those of that
    equilibrium (solved here, not taken from a formula).

Coupled equations (constant speed v; wheel on the beam: y_w = Φq,
ẏ_w = Φq̇ + vΦ′q, ÿ_w = Φq̈ + 2vΦ′q̇ + v²Φ″q, Φ = [φ_n(x_h)] with zero rows
for wheels off the beam).  The contact force pressing wheel h on the beam is
R = P − m_w ÿ_w − (K_wz z + K_ww y_w) − (C_wz ż + C_ww ẏ_w), and

    M_b q̈ + C_b q̇ + K_b q = Φᵀ R,
    M_z z̈ + C_zz ż + K_zz z + K_zw y_w + C_zw ẏ_w = 0,

which, with y_w eliminated, is the linear time-varying system
M(t)ü + C(t)u̇ + K(t)u = F(t) in u = [q; z]:

    M = [[M_b + Φᵀm_wΦ, 0], [0, M_z]]
    C = [[C_b + Φᵀ(2v m_wΦ′ + c_wwΦ), Φᵀ C_wz], [C_zw Φ, C_zz]]
    K = [[K_b + Φᵀ(v² m_wΦ″ + k_wwΦ + v c_wwΦ′), Φᵀ K_wz], [K_zw Φ + v C_zw Φ′, K_zz]]
    F = [Φᵀ P; 0]

(k_ww, c_ww: each wheel hangs on its own springs only, so these blocks are
diagonal.)  It is integrated with Newmark's average-acceleration rule
(β = 1/4, γ = 1/2: second order, unconditionally stable, no numerical
damping), the matrices taken at t + Δt, for all speeds at once (a batch of
small dense systems), from rest with the leading wheel at x = 0 until the
trailing wheel has left the beam.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Standard gravity [m/s²] (the same value the solver uses; DMFs do not depend on it).
G = 9.81


@dataclass(frozen=True)
class SimpleBeam:
    """A simply supported beam and its first ``n_modes`` sine modes."""

    L: float  # m
    EI: float  # N m²
    m: float  # kg/m
    zeta: float  # Rayleigh damping ratio at ω₁ and ω₂
    n_modes: int = 20

    @property
    def wavenumber(self) -> np.ndarray:
        return np.arange(1, self.n_modes + 1) * np.pi / self.L

    @property
    def omega(self) -> np.ndarray:
        """ω_n [rad/s]."""
        return self.wavenumber**2 * np.sqrt(self.EI / self.m)

    @property
    def modal_zeta(self) -> np.ndarray:
        w1, w2 = self.omega[0], self.omega[1]
        alpha, beta = 2 * self.zeta * w1 * w2 / (w1 + w2), 2 * self.zeta / (w1 + w2)
        return alpha / (2 * self.omega) + beta * self.omega / 2

    def static_midspan(self, positions: np.ndarray, loads: np.ndarray) -> np.ndarray:
        """Closed-form static midspan deflection [m] under loads at ``positions`` (…, W); off-beam loads
        count zero.  Point load P at a: P·b(3L² − 4b²)/(48EI), b = min(a, L − a)."""
        a = np.asarray(positions, dtype=float)
        b = np.minimum(a, self.L - a)
        w = loads * b * (3 * self.L**2 - 4 * b * b) / (48 * self.EI)
        return np.where((a >= 0) & (a <= self.L), w, 0.0).sum(axis=-1)


class Train:
    """Rigid bodies, wheels and the spring–dashpots between them, assembled as described above.

    Build it with :meth:`body`, :meth:`wheel` and :meth:`link`, then call :meth:`finish`.
    """

    def __init__(self):
        self.masses: list[float] = []  # per body DOF: mass or pitch inertia
        self.gravity: list[float] = []  # per body DOF: weight [N] (0 for a pitch DOF)
        self.wheel_x: list[float] = []  # offset behind the leading axle [m]
        self.wheel_m: list[float] = []
        self.springs: list[tuple[float, float, dict]] = []

    def body(self, mass: float, inertia: float | None = None) -> tuple[int, int | None]:
        """A rigid body: its heave DOF and (with a pitch inertia) its pitch DOF."""
        self.masses.append(mass)
        self.gravity.append(mass * G)
        heave = len(self.masses) - 1
        if inertia is None:
            return heave, None
        self.masses.append(inertia)
        self.gravity.append(0.0)
        return heave, len(self.masses) - 1

    def wheel(self, offset: float, mass: float) -> str:
        """A wheel at ``offset`` [m] (≤ 0) behind the leading axle; returns its key for :meth:`link`."""
        self.wheel_x.append(offset)
        self.wheel_m.append(mass)
        return f"w{len(self.wheel_x) - 1}"

    def link(self, k: float, c: float, top: dict, bottom: dict) -> None:
        """A spring–dashpot (k [N/m], c [N s/m]) from the point ``bottom`` up to ``top``; a point is
        ``{dof or wheel key: weight}``, e.g. ``{heave: 1, pitch: −L1}`` for the point L1 behind a CG."""
        b = {}
        for sign, point in ((1.0, bottom), (-1.0, top)):
            for key, weight in point.items():
                b[key] = b.get(key, 0.0) + sign * weight
        self.springs.append((k, c, b))

    def finish(self) -> TrainMatrices:
        nz, W = len(self.masses), len(self.wheel_x)
        K, C = np.zeros((nz + W, nz + W)), np.zeros((nz + W, nz + W))
        for k, c, b in self.springs:
            vec = np.zeros(nz + W)
            for key, weight in b.items():
                vec[nz + int(key[1:]) if isinstance(key, str) else key] += weight
            K += k * np.outer(vec, vec)
            C += c * np.outer(vec, vec)
        Kww, Cww = K[nz:, nz:], C[nz:, nz:]
        if np.any(Kww != np.diag(np.diag(Kww))) or np.any(Cww != np.diag(np.diag(Cww))):
            raise ValueError("a spring links two wheels: the wheel blocks must be diagonal")
        # static equilibrium on rigid ground (y_w = 0): K_zz z_s = weights; wheel load = own weight
        # plus the compression of the springs above it
        z_s = np.linalg.solve(K[:nz, :nz], np.array(self.gravity))
        P = np.array(self.wheel_m) * G - K[nz:, :nz] @ z_s
        return TrainMatrices(M_z=np.array(self.masses), K=K, C=C, nz=nz, offset=np.array(self.wheel_x),
                             m_w=np.array(self.wheel_m), P=P)


@dataclass(frozen=True)
class TrainMatrices:
    M_z: np.ndarray  # (nz,) body masses and inertias
    K: np.ndarray  # (nz + W)² over [z; y_w]
    C: np.ndarray
    nz: int
    offset: np.ndarray  # (W,) m behind the leading axle
    m_w: np.ndarray  # (W,) kg
    P: np.ndarray  # (W,) static wheel loads [N]

    @property
    def length(self) -> float:
        """Leading to trailing axle [m]."""
        return float(self.offset.max() - self.offset.min())


def full_vehicles(n_vehicles: int, mc: float, Jc: float, mt: float, Jt: float, mw: float, kp: float, cp: float,
                  ks: float, cs: float, L1: float, L2: float, Lt: float, Ld: float) -> TrainMatrices:
    """A train of four-wheelset vehicles (Lou, Yu & Zeng 2007, Fig. 2): car body (heave, pitch) on two
    bogies (heave, pitch) L1 behind / L2 ahead of its CG by one secondary spring each; each bogie on
    two wheelsets at ∓Lt by one primary spring each.  Vehicles follow each other at L1 + L2 + Ld
    (rear bogie centre to the next vehicle's front bogie centre = Ld); the leading axle is at 0."""
    train = Train()
    pitch = L1 + L2 + Ld
    for j in range(n_vehicles):
        front = -Lt - j * pitch  # front bogie centre
        rear = front - L1 - L2
        yc, tc = train.body(mc, Jc)
        for centre, arm in ((rear, -L1), (front, L2)):
            yt = _bogie(train, centre, mt, Jt, mw, kp, cp, Lt)
            train.link(ks, cs, top={yc: 1.0, tc: arm}, bottom={yt: 1.0})
    return train.finish()


def _bogie(train: Train, centre: float, mt: float, Jt: float, mw: float, kp: float, cp: float, Lt: float) -> int:
    """A bogie (heave, pitch) centred at ``centre`` on two wheelsets at ∓Lt, one primary spring each;
    returns its heave DOF."""
    yt, tt = train.body(mt, Jt)
    for s in (-Lt, Lt):
        w = train.wheel(centre + s, mw)
        train.link(kp, cp, top={yt: 1.0, tt: s}, bottom={w: 1.0})
    return yt


def half_vehicles(n_vehicles: int, mc: float, mt: float, Jt: float, mw: float, kp: float, cp: float,
                  ks: float, cs: float, L1: float, L2: float, Lt: float, Ld: float) -> TrainMatrices:
    """Each vehicle as two half vehicles (Lou, Yu & Zeng 2007, Fig. 5) at its bogie positions: a car-body
    mass without pitch (m_c·L2/(L1+L2) over the rear bogie, m_c·L1/(L1+L2) over the front one) on a
    secondary spring over a bogie (heave, pitch) on two wheelsets at ∓Lt."""
    train = Train()
    pitch = L1 + L2 + Ld
    for j in range(n_vehicles):
        front = -Lt - j * pitch
        rear = front - L1 - L2
        for centre, body_mass in ((rear, mc * L2 / (L1 + L2)), (front, mc * L1 / (L1 + L2))):
            yc, _ = train.body(body_mass)
            yt = _bogie(train, centre, mt, Jt, mw, kp, cp, Lt)
            train.link(ks, cs, top={yc: 1.0}, bottom={yt: 1.0})
    return train.finish()


def sprung_mass(masses: list[float], springs: list[tuple[float, float]], wheel_mass: float,
                offset: float = 0.0) -> TrainMatrices:
    """One wheel under a stack of sprung masses: ``masses`` top to bottom (heave only), each on the
    spring–dashpot ``springs[i] = (k, c)`` below it, the last one standing on a single wheel of
    ``wheel_mass`` at ``offset``.  One mass and one spring is the classical sprung mass; two (body over
    bogie) is a quarter/half vehicle reduced to one contact point."""
    train = Train()
    bodies = [train.body(mass)[0] for mass in masses]
    for upper, lower, spring in zip(bodies, bodies[1:], springs):
        train.link(*spring, top={upper: 1.0}, bottom={lower: 1.0})
    w = train.wheel(offset, wheel_mass)
    train.link(*springs[len(bodies) - 1], top={bodies[-1]: 1.0}, bottom={w: 1.0})
    return train.finish()


@dataclass
class Crossing:
    """Results of :func:`cross` for S speeds: ``time`` (S, n+1) [s], ``midspan`` deflection (S, n+1) [m],
    ``q`` modal coordinates (S, n+1, N) and ``z`` body DOFs (S, n+1, nz)."""

    speeds: np.ndarray
    time: np.ndarray
    midspan: np.ndarray
    q: np.ndarray | None  # None unless keep_states
    z: np.ndarray | None


def dot(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per speed s and wheel w: Σ_n X[s, w, n] y[s, n]."""
    return np.einsum("swn,sn->sw", X, y)


def cross(beam: SimpleBeam, train: TrainMatrices, speeds: np.ndarray, n_steps: int,
          keep_states: bool = False) -> Crossing:
    """Integrate the crossing at every speed [m/s] with ``n_steps`` equal Newmark steps over the passage
    (leading axle from x = 0 until the trailing axle leaves x = L), all speeds at once.

    Average acceleration at t₁ = t + Δt: with the predictors ũ = u + Δt u̇ + Δt²/4 ü, ṽ = u̇ + Δt/2 ü,
    (M₁ + Δt/2 C₁ + Δt²/4 K₁) ü₁ = F₁ − C₁ṽ − K₁ũ, then u₁ = ũ + Δt²/4 ü₁, u̇₁ = ṽ + Δt/2 ü₁.
    The body block A_zz = M_z + Δt/2 C_zz + Δt²/4 K_zz of that matrix is constant, so the bodies are
    eliminated: (A_qq − A_qz A_zz⁻¹ A_zq) ü_q = r_q − A_qz A_zz⁻¹ r_z, ü_z = A_zz⁻¹ (r_z − A_zq ü_q), with
    A_qz = Φᵀ B_wz, A_zq = B_zw Φ + (Δt²/4) v C_zw Φ′, B = Δt/2 C + Δt²/4 K.
    """
    v = np.asarray(speeds, dtype=float)
    S, N, nz = v.size, beam.n_modes, train.nz
    kn = beam.wavenumber
    Mb = np.full(N, beam.m * beam.L / 2)
    Kb = Mb * beam.omega**2
    Cb = Mb * 2 * beam.modal_zeta * beam.omega
    Kzz, Kzw, Kwz = train.K[:nz, :nz], train.K[:nz, nz:], train.K[nz:, :nz]
    Czz, Czw, Cwz = train.C[:nz, :nz], train.C[:nz, nz:], train.C[nz:, :nz]
    k_ww, c_ww = np.diag(train.K)[nz:], np.diag(train.C)[nz:]
    m_w, P = train.m_w, train.P

    dt = (beam.L + train.length) / v / n_steps  # (S,)
    a2, a4 = (dt / 2)[:, None, None], (dt * dt / 4)[:, None, None]
    vv = v[:, None, None]
    A_zz = np.diag(train.M_z)[None] + a2 * Czz + a4 * Kzz  # (S, nz, nz)
    A_zz_inv = np.linalg.inv(A_zz)
    B_wz = a2 * Cwz + a4 * Kwz  # (S, W, nz)
    B_zw = a2 * Czw + a4 * Kzw  # (S, nz, W)
    D_zw = a4 * vv * Czw  # (S, nz, W): multiplies Φ′
    H = B_wz @ A_zz_inv  # (S, W, nz)
    H1, H2 = H @ B_zw, H @ D_zw  # (S, W, W)
    A_qq_diag = Mb + a2[:, :, 0] * Cb + a4[:, :, 0] * Kb  # (S, N)
    iq = np.arange(N)
    # per-wheel coefficients of Φ, Φ′, Φ″ in A_qq = diag + Φᵀ(g0 Φ + g1 Φ′ + g2 Φ″)
    g0 = (m_w + a2[:, :, 0] * c_ww + a4[:, :, 0] * k_ww)[:, :, None]  # (S, W, 1)
    g1 = (a2[:, :, 0] * 2 * v[:, None] * m_w + a4[:, :, 0] * v[:, None] * c_ww)[:, :, None]
    g2 = (a4[:, :, 0] * v[:, None] ** 2 * m_w)[:, :, None]

    u, ud, udd = np.zeros((S, N + nz)), np.zeros((S, N + nz)), np.zeros((S, N + nz))  # at rest, F(0) = 0
    mid = np.sin(kn * beam.L / 2)
    midspan = np.zeros((S, n_steps + 1))
    q_hist = np.zeros((S, n_steps + 1, N)) if keep_states else None
    z_hist = np.zeros((S, n_steps + 1, nz)) if keep_states else None
    h, h2 = dt[:, None], dt[:, None] ** 2
    # e^{i kn x} of every wheel and mode, advanced by the constant rotation e^{i kn v Δt} per step
    # (recomputed directly every 100 steps, so round-off cannot build up)
    turn = np.exp(1j * kn[None, None, :] * (v * dt)[:, None, None])  # (S, 1, N)
    for k in range(1, n_steps + 1):
        x = v[:, None] * (k * dt)[:, None] + train.offset[None, :]  # (S, W)
        on = ((x >= 0) & (x <= beam.L)).astype(float)[:, :, None]
        if k % 100 == 1:
            rot = np.exp(1j * x[:, :, None] * kn)
        else:
            rot = rot * turn
        Phi = on * rot.imag  # (S, W, N): sin(kn x)
        dPhi = on * rot.real * kn  # kn cos(kn x)
        ddPhi = -kn**2 * Phi
        PhiT = Phi.transpose(0, 2, 1)

        u_p = u + h * ud + h2 / 4 * udd
        v_p = ud + h / 2 * udd
        uq, uz, vq, vz = u_p[:, :N], u_p[:, N:], v_p[:, :N], v_p[:, N:]
        y, y1, y2 = dot(Phi, uq), dot(dPhi, uq), dot(ddPhi, uq)  # wheel y_w and its x-derivatives
        yv, y1v = dot(Phi, vq), dot(dPhi, vq)
        yd = yv + v[:, None] * y1  # ẏ_w
        # wheel force on the beam less P and less the m_w Φ q̈ part, at the predicted state
        wheel = (m_w * (2 * v[:, None] * y1v + v[:, None] ** 2 * y2) + c_ww * yd + k_ww * y
                 + vz @ Cwz.T + uz @ Kwz.T)
        r_q = np.einsum("sw,swn->sn", P - wheel, Phi) - Cb * vq - Kb * uq
        r_z = -(vz @ Czz.T + uz @ Kzz.T + yd @ Czw.T + y @ Kzw.T)

        G = g0 * Phi + g1 * dPhi + g2 * ddPhi - H1 @ Phi - H2 @ dPhi  # (S, W, N)
        A = PhiT @ G
        A[:, iq, iq] += A_qq_diag
        rhs = r_q - np.einsum("swn,sw->sn", Phi, np.einsum("swz,sz->sw", H, r_z))
        aq = np.linalg.solve(A, rhs[..., None])[..., 0]
        A_zq_aq = np.einsum("szw,sw->sz", B_zw, dot(Phi, aq)) + np.einsum("szw,sw->sz", D_zw, dot(dPhi, aq))
        az = np.einsum("syz,sz->sy", A_zz_inv, r_z - A_zq_aq)
        udd = np.concatenate([aq, az], axis=1)
        u = u_p + h2 / 4 * udd
        ud = v_p + h / 2 * udd
        midspan[:, k] = u[:, :N] @ mid
        if keep_states:
            q_hist[:, k], z_hist[:, k] = u[:, :N], u[:, N:]
    time = np.arange(n_steps + 1)[None, :] * dt[:, None]
    return Crossing(v, time, midspan, q_hist, z_hist)


def static_midspan_max(beam: SimpleBeam, train: TrainMatrices, dx: float = 0.01) -> float:
    """Largest static midspan deflection [m] over train positions on a grid of ``dx`` [m] (closed form)."""
    x_lead = np.arange(0.0, beam.L + train.length + dx, dx)
    return float(beam.static_midspan(x_lead[:, None] + train.offset[None, :], train.P[None, :]).max())


def static_midspan_modal(beam: SimpleBeam, train: TrainMatrices, x_lead: np.ndarray) -> np.ndarray:
    """Static midspan deflection [m] from the same N sine modes (q_n = Σ_h P_h φ_n(x_h)/(m̄L/2 · ω_n²))."""
    x = np.asarray(x_lead, dtype=float)[:, None] + train.offset[None, :]
    on = ((x >= 0) & (x <= beam.L))[:, :, None]
    Phi = np.where(on, np.sin(x[:, :, None] * beam.wavenumber), 0.0)
    q = np.einsum("twn,w->tn", Phi, train.P) / (beam.m * beam.L / 2 * beam.omega**2)
    return q @ np.sin(beam.wavenumber * beam.L / 2)
