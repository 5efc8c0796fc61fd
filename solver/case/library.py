"""The train library's data: named load models a case's train may refer to by name.

Units: SI (m, kg, N).

**HSLM-A** (EN 1991-2, 6.4.6.1.1 and Annex E, Figure 6.12 / Table 6.3): N
intermediate coaches of length D with articulated bogies of axle spacing d,
two end coaches and two power cars; every one of the 2N + 14 axles carries
the point force P.  From the head: power-car axles at 0, 3, 14 and 17 m; the
end coach's own bogie at 17 + 3.525 m and d behind it; the coupling between
power car and end coach midway, at c = 17 + 3.525/2 = 18.7625 m; the shared
bogie centres at c + kD, k = 1 … N + 1; the rear half the mirror image, so
that the last axle is at 2c + (N + 2) D (HSLM-A1: 37.525 + 20 · 18 = 397.525 m).

**lou2007-table1**: the vehicle of Lou, Yu & Zeng (2007), Table 1.
"""

from __future__ import annotations

from functools import cache

#: EN 1991-2 Table 6.3: HSLM-A name → (N coaches, coach length D [m], bogie axle spacing d [m], point force P [N]).
HSLM_A: dict[str, tuple[int, float, float, float]] = {
    "HSLM-A1": (18, 18.0, 2.0, 170e3),
    "HSLM-A2": (17, 19.0, 3.5, 200e3),
    "HSLM-A3": (16, 20.0, 2.0, 180e3),
    "HSLM-A4": (15, 21.0, 3.0, 190e3),
    "HSLM-A5": (14, 22.0, 2.0, 170e3),
    "HSLM-A6": (13, 23.0, 2.0, 180e3),
    "HSLM-A7": (13, 24.0, 2.0, 190e3),
    "HSLM-A8": (12, 25.0, 2.5, 190e3),
    "HSLM-A9": (11, 26.0, 2.0, 210e3),
    "HSLM-A10": (11, 27.0, 2.0, 210e3),
}

#: Power-car axles from the head of an HSLM-A train [m], and the gap to the end coach's first axle.
HSLM_POWER_CAR = (0.0, 3.0, 14.0, 17.0)
HSLM_GAP = 3.525

#: The paper's Table 1 vehicle (Lou, Yu & Zeng 2007), as a case's ``vehicle`` block without ``model``.
LOU2007_TABLE1 = {
    "car_body": {"mass": 41750.0, "pitch_inertia": 2.08e6},
    "bogie": {"mass": 3040.0, "pitch_inertia": 3930.0},
    "wheelset": {"mass": 1780.0},
    "primary": {"stiffness": 1.18e6, "damping": 3.92e4},
    "secondary": {"stiffness": 5.3e5, "damping": 9.02e4},
    "geometry": {"L1": 8.75, "L2": 8.75, "Lt": 1.25},
}
#: Table 1 train: five vehicles, 6 m from a rear bogie centre to the next vehicle's front bogie centre.
LOU2007_N_VEHICLES, LOU2007_LD = 5, 6.0

LIBRARY = tuple(HSLM_A) + ("lou2007-table1",)


@cache  # every size rule asks for the train's consist: an envelope asks thousands of times
def hslm_a_axles(N: int, D: float, d: float) -> tuple[float, ...]:
    """Axle positions from the head [m] of an HSLM-A train with N coaches of length D, bogie axle spacing d.

    >>> x = hslm_a_axles(18, 18.0, 2.0)
    >>> len(x), x[-1]
    (50, 397.525)
    """
    first = HSLM_POWER_CAR[-1] + HSLM_GAP  # the end coach's first axle
    front = list(HSLM_POWER_CAR) + [first, first + d]
    coupling = HSLM_POWER_CAR[-1] + HSLM_GAP / 2
    shared = [coupling + k * D + s * d / 2 for k in range(1, N + 2) for s in (-1.0, 1.0)]
    last = 2 * coupling + (N + 2) * D
    return tuple(front + shared + [last - x for x in reversed(front)])
