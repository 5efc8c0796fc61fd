"""Signal filtering of response series: the deck-acceleration low-pass.

The filter (:func:`lowpass`): a Butterworth low-pass of order
:data:`FILTER_ORDER` run forward and backward (``scipy.signal.sosfiltfilt``):
zero phase, gain |H(f)|² = 1/(1 + (f/f_c)^(2·order)), i.e. −6 dB at f_c, the
cut-off f_c = max(30 Hz, 1.5 f1, f3) of the monitor's bridge
(:func:`solver.model.modes.filter_cutoff_hz`, EN 1990 A2.4.4.2.1(4)P).
"""

from __future__ import annotations

import numpy as np

from solver.model.modes import filter_cutoff_hz

#: Order of the Butterworth low-pass (applied twice, forward and backward).
FILTER_ORDER = 4


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float, order: int = FILTER_ORDER) -> np.ndarray:
    """Zero-phase Butterworth low-pass of the series ``x`` sampled every ``dt`` [s] at ``cutoff_hz`` [Hz].

    Where the cut-off is not below the Nyquist frequency 1/(2 dt) the series has nothing above it to
    remove and is returned unchanged.

    >>> t = np.arange(0, 1, 1e-3)
    >>> y = lowpass(np.sin(2 * np.pi * 5 * t) + np.sin(2 * np.pi * 200 * t), 1e-3, 45.0)
    >>> bool(np.abs(y - np.sin(2 * np.pi * 5 * t))[100:-100].max() < 1e-3)
    True
    """
    import scipy.signal  # here, not at import: it costs 0.4 s of every process start

    x = np.asarray(x, dtype=float)
    if cutoff_hz >= 0.5 / dt or x.size < 2:
        return x.copy()
    wn = cutoff_hz * 2 * dt
    sos = butterworth_sos(order, wn) if order % 2 == 0 else scipy.signal.butter(order, wn, output="sos")
    padlen = min(3 * (2 * len(sos) + 1), x.size - 1)
    return scipy.signal.sosfiltfilt(sos, x, padlen=padlen)


def butterworth_sos(order: int, wn: float) -> np.ndarray:
    """Second-order sections of the digital Butterworth low-pass of even ``order`` at ``wn`` (the cut-off over
    the Nyquist frequency): ``scipy.signal.butter``'s poles and zeros (bilinear transform), one conjugate pole
    pair and a double zero at z = −1 per section, the gain in the first (what ``butter(..., output="sos")``
    gives, without its slower general pairing)."""
    import scipy.signal

    z, p, k = scipy.signal.butter(order, wn, btype="low", output="zpk")
    upper = np.sort_complex(p[p.imag > 0])
    sos = np.zeros((upper.size, 6))
    sos[:, :3] = [1.0, 2.0, 1.0]
    sos[:, 3], sos[:, 4], sos[:, 5] = 1.0, -2 * upper.real, np.abs(upper) ** 2
    sos[0, :3] *= k
    return sos


def filter_record(bridge_modes: list[dict]) -> dict:
    """What the results say about the deck-acceleration filter."""
    return {"type": "butterworth_lowpass", "order": FILTER_ORDER, "zero_phase": True,
            "implementation": "scipy.signal.sosfiltfilt (forward and backward: -6 dB at the cut-off)",
            "cutoff_rule": "max(30 Hz, 1.5 f1, f3) of the monitor's bridge (EN 1990 A2.4.4.2.1(4)P)",
            "cutoff_hz": [filter_cutoff_hz(m["frequency_hz"]) for m in bridge_modes]}
