"""Step-by-step integration: Newmark-β and Wilson-θ as one rule.

Both impose equilibrium  M ü + C u̇ + K u = F  at t_eq = t + τΔt and assume
the Newmark interpolation with parameters (β, γ) over the stretched step
τΔt:

* Newmark (τ = 1): γ = 1/2 is second-order accurate without numerical
  damping, γ > 1/2 damps; 2β ≥ γ ≥ 1/2 is unconditionally stable.  Presets:
  average acceleration (β = 1/4, γ = 1/2), linear acceleration (β = 1/6).
* Wilson-θ (τ = θ, β = 1/6, γ = 1/2): linear acceleration over θΔt;
  unconditionally stable for θ ≥ 1.37; the paper uses θ = 1.4.

With τΔt = h the effective system is

    (K + c0 M + c1 C) u_eq = F_eq + M (c0 u + c2 u̇ + c4 ü) + C (c1 u + c3 u̇ + c5 ü)

    c0 = 1/(β h²), c1 = γ/(β h), c2 = 1/(β h), c3 = γ/β − 1,
    c4 = 1/(2β) − 1, c5 = h (γ/(2β) − 1)

and the state at t + Δt follows from the acceleration at t_eq,
ü_eq = c0 (u_eq − u) − c2 u̇ − c4 ü, interpolated back:
ü₁ = ü + (ü_eq − ü)/τ, u̇₁ = u̇ + Δt((1−γ) ü + γ ü₁),
u₁ = u + Δt u̇ + Δt²((1/2 − β) ü + β ü₁).  (Bathe, *Finite Element Procedures*, 9.2.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from solver.case import Newmark, WilsonTheta

#: Newmark presets (β, γ).
AVERAGE_ACCELERATION = (0.25, 0.5)
LINEAR_ACCELERATION = (1.0 / 6.0, 0.5)


@dataclass(frozen=True)
class StepRule:
    """One integration rule at a fixed Δt [s]; ``coefficients`` feed the compiled kernel."""

    dt: float
    tau: float
    beta: float
    gamma: float

    @classmethod
    def from_case(cls, integrator: WilsonTheta | Newmark, dt: float) -> StepRule:
        if integrator.method == "wilson_theta":
            return cls(dt, integrator.theta, *LINEAR_ACCELERATION)
        return cls(dt, 1.0, integrator.beta, integrator.gamma)

    @property
    def unconditionally_stable(self) -> bool:
        if self.tau == 1.0:
            return 2 * self.beta >= self.gamma >= 0.5
        return self.tau >= 1.37

    @property
    def coefficients(self) -> np.ndarray:
        """``[dt, tau, beta, gamma, c0, c1, c2, c3, c4, c5]``."""
        b, g, h = self.beta, self.gamma, self.tau * self.dt
        return np.array([self.dt, self.tau, b, g, 1 / (b * h * h), g / (b * h), 1 / (b * h),
                         g / b - 1, 1 / (2 * b) - 1, h * (g / (2 * b) - 1)])


@njit(cache=True, inline="always")
def history_at(c: np.ndarray, u: np.ndarray, v: np.ndarray, a: np.ndarray, hM: np.ndarray, hC: np.ndarray,
               i: int) -> None:
    """hM[i] = c0 u + c2 u̇ + c4 ü and hC[i] = c1 u + c3 u̇ + c5 ü of DOF i (the RHS multiplies M hM + C hC)."""
    hM[i] = c[4] * u[i] + c[6] * v[i] + c[8] * a[i]
    hC[i] = c[5] * u[i] + c[7] * v[i] + c[9] * a[i]


@njit(cache=True)
def history_vectors(c: np.ndarray, u: np.ndarray, v: np.ndarray, a: np.ndarray, hM: np.ndarray, hC: np.ndarray) -> None:
    """:func:`history_at` of every DOF."""
    for i in range(u.size):
        history_at(c, u, v, a, hM, hC, i)


@njit(cache=True, inline="always")
def advance_at(c: np.ndarray, u: np.ndarray, v: np.ndarray, a: np.ndarray, i: int, u_eq: float) -> None:
    """Overwrite (u, v, a) of DOF i at t with its state at t + Δt from its solution ``u_eq`` at t + τΔt."""
    dt, tau, beta, gamma = c[0], c[1], c[2], c[3]
    a_eq = c[4] * (u_eq - u[i]) - c[6] * v[i] - c[8] * a[i]
    a1 = a[i] + (a_eq - a[i]) * (1.0 / tau)  # (a multiplication: the reciprocal is hoisted out of the loops)
    u[i] = u[i] + dt * v[i] + dt * dt * ((0.5 - beta) * a[i] + beta * a1)
    v[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * a1)
    a[i] = a1


@njit(cache=True)
def correction_coefficients(c: np.ndarray) -> np.ndarray:
    """How :func:`advance_at`'s new state and its history terms (:func:`history_at`) change with the solution
    u_eq it was given (the step is linear in u_eq): [∂u₁, ∂u̇₁, ∂ü₁, ∂hM, ∂hC] per unit of u_eq, from
    ∂ü₁/∂u_eq = c0/τ, ∂u̇₁ = γΔt ∂ü₁, ∂u₁ = βΔt² ∂ü₁."""
    dt, tau, beta, gamma = c[0], c[1], c[2], c[3]
    da = c[4] / tau
    du, dv = dt * dt * beta * da, dt * gamma * da
    return np.array([du, dv, da, c[4] * du + c[6] * dv + c[8] * da, c[5] * du + c[7] * dv + c[9] * da])


@njit(cache=True)
def advance(c: np.ndarray, u: np.ndarray, v: np.ndarray, a: np.ndarray, u_eq: np.ndarray) -> None:
    """Overwrite (u, v, a) at t with the state at t + Δt from the solution u_eq at t + τΔt (:func:`advance_at`)."""
    for i in range(u.size):
        advance_at(c, u, v, a, i, u_eq[i])
