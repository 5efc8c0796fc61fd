"""Bernoulli–Euler beam element (cubic Hermite) and its shape functions.

DOF order of an element: ``[w1, θ1, w2, θ2]`` — deflection (m, downward
positive) and rotation θ = dw/dx (rad) at the left and right node.  ξ is the
local coordinate from the left node, 0 ≤ ξ ≤ l (paper, eq. 12):

    N1 = 1 − 3(ξ/l)² + 2(ξ/l)³      N2 = ξ [1 − 2(ξ/l) + (ξ/l)²]
    N3 = 3(ξ/l)² − 2(ξ/l)³          N4 = ξ [(ξ/l)² − (ξ/l)]

The element matrices are the consistent ones of eqs. 12, 13, 15, 16:
stiffness ∫ EI N″ᵀN″ dξ, mass ∫ m̄ NᵀN dξ, and for the rail bed
∫ k NᵀN dξ (same shape as the mass).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def beam_stiffness(EI: float, l: float) -> np.ndarray:
    """Element stiffness ∫₀ˡ EI N″ᵀN″ dξ [N/m, N, N m], DOF order [w1, θ1, w2, θ2]."""
    return EI / l**3 * np.array(
        [
            [12.0, 6 * l, -12.0, 6 * l],
            [6 * l, 4 * l * l, -6 * l, 2 * l * l],
            [-12.0, -6 * l, 12.0, -6 * l],
            [6 * l, 2 * l * l, -6 * l, 4 * l * l],
        ]
    )


def consistent_mass(m: float, l: float) -> np.ndarray:
    """Element matrix ∫₀ˡ m NᵀN dξ for a per-length m (mass [kg/m], bed stiffness [N/m²] or damping [N s/m²])."""
    return m * l / 420.0 * np.array(
        [
            [156.0, 22 * l, 54.0, -13 * l],
            [22 * l, 4 * l * l, 13 * l, -3 * l * l],
            [54.0, 13 * l, 156.0, -22 * l],
            [-13 * l, -3 * l * l, -22 * l, 4 * l * l],
        ]
    )


@njit(cache=True)
def hermite(xi: float, l: float, out: np.ndarray) -> None:
    """Shape functions at ξ and their x-derivatives: ``out[0] = N``, ``out[1] = N′``, ``out[2] = N″``.

    ``out`` has shape (3, 4); derivatives are with respect to x (1/m, 1/m²).
    """
    s = xi / l
    out[0, 0] = 1.0 - 3.0 * s * s + 2.0 * s * s * s
    out[0, 1] = xi * (1.0 - 2.0 * s + s * s)
    out[0, 2] = 3.0 * s * s - 2.0 * s * s * s
    out[0, 3] = xi * (s * s - s)
    out[1, 0] = (-6.0 * s + 6.0 * s * s) / l
    out[1, 1] = 1.0 - 4.0 * s + 3.0 * s * s
    out[1, 2] = (6.0 * s - 6.0 * s * s) / l
    out[1, 3] = 3.0 * s * s - 2.0 * s
    out[2, 0] = (-6.0 + 12.0 * s) / (l * l)
    out[2, 1] = (-4.0 + 6.0 * s) / l
    out[2, 2] = (6.0 - 12.0 * s) / (l * l)
    out[2, 3] = (6.0 * s - 2.0) / l
