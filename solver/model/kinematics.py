"""Where the wheels are: train motion and the shape functions under each wheel.

The leading axle is at x = 0 at t = 0 and moves as x(t) = v₀t + a t²/2 with
speed v(t) = v₀ + a t (m, m/s, m/s²).  A wheel at offset o (≤ 0) behind the
leading axle is at x(t) + o.  It lies on the running surface (the rail, or
the bridge decks without track) when 0 ≤ x ≤ L_run; there it sits on running
element e = ⌊x/l⌋ at ξ = x − e·l, and its deflection is y_w = N q + r.  Off
the running surface it rests on rigid ground: its row N is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from solver.model.elements import hermite


@dataclass(frozen=True)
class Motion:
    """Constant-acceleration motion of the train: initial speed v0 [m/s], acceleration a [m/s²]."""

    v0: float
    a: float

    def position(self, t):
        return self.v0 * t + 0.5 * self.a * t * t

    def speed(self, t):
        return self.v0 + self.a * t


@njit(cache=True)
def wheel_shapes(x_lead: float, offset: np.ndarray, l: float, n_elements: int,
                 shapes: np.ndarray, element: np.ndarray) -> None:
    """Fill, for every wheel h, ``shapes[h] = [N, N′, N″]`` (3×4) and the running element under it
    (``element[h] = −1`` when the wheel is off the running surface; its shapes are then zero)."""
    length = n_elements * l
    tol = 1e-9 * l
    for h in range(offset.size):
        x = x_lead + offset[h]
        if x < -tol or x > length + tol:
            element[h] = -1
            shapes[h, :, :] = 0.0
            continue
        e = min(max(int(np.floor(x / l)), 0), n_elements - 1)
        element[h] = e
        hermite(min(max(x - e * l, 0.0), l), l, shapes[h])


@njit(cache=True, nogil=True)
def wheel_shapes_over_time(x_lead: np.ndarray, offset: np.ndarray, l: float, n_elements: int):
    """:func:`wheel_shapes` at every instant of ``x_lead``: arrays (T, W, 3, 4) and (T, W)."""
    T, W = x_lead.size, offset.size
    shapes = np.zeros((T, W, 3, 4))
    element = np.full((T, W), -1, dtype=np.int64)
    for k in range(T):
        wheel_shapes(x_lead[k], offset, l, n_elements, shapes[k], element[k])
    return shapes, element
