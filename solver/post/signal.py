"""Signal filtering of response series: the deck-acceleration low-pass.

The filter (:func:`lowpass`): a Butterworth low-pass of order
:data:`FILTER_ORDER` run forward and backward (:func:`sosfiltfilt`): zero
phase, gain |H(f)|² = 1/(1 + (f/f_c)^(2·order)), i.e. −6 dB at f_c, the
cut-off f_c = max(30 Hz, 1.5 f1, f3) of the monitor's bridge
(:func:`solver.model.modes.filter_cutoff_hz`, EN 1990 A2.4.4.2.1(4)P).

The design and the filtering are those of ``scipy.signal.butter(order, wn, output="sos")`` and
``scipy.signal.sosfiltfilt`` (same poles, same second-order sections in direct form II transposed, same odd
extension and steady-state initial conditions; equal to theirs to rounding, tests/solver/test_checks.py),
here so that a process does not import ``scipy.signal`` (≈ 0.4 s, it pulls in scipy.stats).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

from solver.model.modes import filter_cutoff_hz

#: Order of the Butterworth low-pass (applied twice, forward and backward).
FILTER_ORDER = 4


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float, order: int = FILTER_ORDER) -> np.ndarray:
    """Zero-phase Butterworth low-pass of the series ``x`` sampled every ``dt`` [s] at ``cutoff_hz`` [Hz]
    (``order`` even).

    Where the cut-off is not below the Nyquist frequency 1/(2 dt) the series has nothing above it to
    remove and is returned unchanged.

    >>> t = np.arange(0, 1, 1e-3)
    >>> y = lowpass(np.sin(2 * np.pi * 5 * t) + np.sin(2 * np.pi * 200 * t), 1e-3, 45.0)
    >>> bool(np.abs(y - np.sin(2 * np.pi * 5 * t))[100:-100].max() < 1e-3)
    True
    """
    x = np.asarray(x, dtype=float)
    if cutoff_hz >= 0.5 / dt or x.size < 2:
        return x.copy()
    sos = butterworth_sos(order, cutoff_hz * 2 * dt)
    return sosfiltfilt(sos, x, padlen=min(3 * (2 * len(sos) + 1), x.size - 1))


def butterworth_sos(order: int, wn: float) -> np.ndarray:
    """Second-order sections of the digital Butterworth low-pass of even ``order`` at ``wn`` (the cut-off over
    the Nyquist frequency), as ``scipy.signal.butter(order, wn, output="sos")``: the analog prototype's poles
    −exp(iπm/(2·order)), m = 1 − order … order − 1, scaled to the pre-warped cut-off 4 tan(π wn/2) and mapped
    by the bilinear transform z = (4 + s)/(4 − s); one conjugate pole pair and a double zero at z = −1 per
    section, the gain in the first."""
    if order < 2 or order % 2:
        raise ValueError(f"the Butterworth order must be even and at least 2, got {order}")
    warped = 4.0 * math.tan(math.pi * wn / 2.0)  # 2 fs tan(π wn/fs), fs = 2
    analog = [-warped * cmath.exp(1j * math.pi * m / (2 * order)) for m in range(1 - order, order, 2)]
    poles = [(4.0 + s) / (4.0 - s) for s in analog]
    gain = warped ** order * (1.0 / math.prod(4.0 - s for s in analog)).real
    upper = sorted((p for p in poles if p.imag > 0), key=lambda p: (p.real, p.imag))
    sos = np.array([[1.0, 2.0, 1.0, 1.0, -2.0 * p.real, abs(p) ** 2] for p in upper])
    sos[0, :3] *= gain
    return sos


def sosfiltfilt(sos: np.ndarray, x: np.ndarray, padlen: int) -> np.ndarray:
    """The series ``x`` filtered forward and backward by the second-order sections ``sos`` (rows
    [b0, b1, b2, 1, a1, a2]), as ``scipy.signal.sosfiltfilt(sos, x, padlen=padlen)``: ``x`` extended at both
    ends by ``padlen`` samples of its odd reflection, each pass started from the steady state of a step of
    its first sample (:func:`steady_state`)."""
    if not 0 < padlen < x.size:
        raise ValueError(f"padlen must be between 1 and the series length − 1 = {x.size - 1}, got {padlen}")
    ext = np.concatenate((2 * x[0] - x[padlen:0:-1], x, 2 * x[-1] - x[-2:-(padlen + 2):-1]))
    zi = steady_state(sos)
    y = np.empty_like(ext)
    _sosfilt(sos, ext, zi * ext[0], y)
    back = y[::-1].copy()
    _sosfilt(sos, back, zi * back[0], y)
    return y[::-1][padlen:-padlen].copy()


def steady_state(sos: np.ndarray) -> np.ndarray:
    """Initial states (n_sections, 2) of the cascade for the steady state of a unit step (``sosfilt_zi``):
    per section z = A z + B with A = [[−a1, 1], [−a2, 0]], B = b[1:] − a[1:] b0, i.e.
    z0 = (B0 + B1)/(1 + a1 + a2), z1 = B1 − a2 z0, scaled by the gains b.sum()/a.sum() of the sections before."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s, (b0, b1, b2, a0, a1, a2) in enumerate(sos.tolist()):
        B0, B1 = b1 - a1 * b0, b2 - a2 * b0
        z0 = (B0 + B1) / (1.0 + a1 + a2)
        zi[s] = scale * z0, scale * (B1 - a2 * z0)
        scale *= (b0 + b1 + b2) / (a0 + a1 + a2)
    return zi


@njit(cache=True, nogil=True)
def _sosfilt(sos, x, zi, y):
    """y = the cascade of sections ``sos`` applied to x from states ``zi`` (direct form II transposed)."""
    z = zi.copy()
    for n in range(x.size):
        x_cur = x[n]
        for s in range(sos.shape[0]):
            x_new = sos[s, 0] * x_cur + z[s, 0]
            z[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + z[s, 1]
            z[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        y[n] = x_cur


def filter_record(bridge_modes: list[dict]) -> dict:
    """What the results say about the deck-acceleration filter."""
    return {"type": "butterworth_lowpass", "order": FILTER_ORDER, "zero_phase": True,
            "implementation": "second-order sections forward and backward, odd extension, steady-state initial "
                              "conditions, as scipy.signal.sosfiltfilt (-6 dB at the cut-off)",
            "cutoff_rule": "max(30 Hz, 1.5 f1, f3) of the monitor's bridge (EN 1990 A2.4.4.2.1(4)P)",
            "cutoff_hz": [filter_cutoff_hz(m["frequency_hz"]) for m in bridge_modes]}
