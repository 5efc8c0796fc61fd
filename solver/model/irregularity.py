"""Vertical irregularity r(x) of the running surface: measured profiles and PSD synthesis.

Units: x and r in m (r downward positive, paper Sect. 2), r′ dimensionless,
r″ in 1/m; spatial circular frequency Ω = 2π/λ in rad/m; PSDs S(Ω) in
m²/(rad/m), **one-sided**: the variance is σ² = ∫₀^∞ S(Ω) dΩ.

The case's ``irregularity`` (:mod:`solver.case`) is the profile of the rail
top or, with ``"track": null``, of the deck surface the wheels run on, in the
model's x (from the left end of the track, or from the start of the first
bridge).  It enters eq. (28) through r, r′, r″ at every wheel on the running
surface; a wheel off it rests on rigid smooth ground (r = 0).

Kinds:

* ``profile`` — samples (x_i, r_i) covering the running surface,
  interpolated by :class:`scipy.interpolate.CubicSpline` (not-a-knot), so r′
  and r″ are continuous (r″ piecewise linear).
* ``psd`` — the spectral-representation sum (Shinozuka & Jan 1972)

      r(x) = Σ_k a_k cos(Ω_k x + φ_k),   a_k = √(2 S(Ω_k) ΔΩ),

  with n_waves frequencies Ω_k = Ω_min + (k + ½) ΔΩ at the centres of equal
  bins of the band [2π/λ_max, 2π/λ_min] and phases φ_k uniform on [0, 2π)
  from ``numpy.random.default_rng(seed)``: the same seed, spectrum, band and
  n_waves give the same r(x) in every case (for a given NumPy).  The profile
  repeats every 2π/ΔΩ (checked to exceed the running surface).  It is
  evaluated exactly, by one inverse FFT, on a grid of spacing ≤ λ_min/32
  over the running surface and interpolated by a cubic spline there (r″ of
  the shortest waves then within about 0.3 % of the exact sum's).
* ``sinusoid`` — r = A sin(2πx/λ) (exact derivatives).

Every kind may take a ``ramp`` length b: r is multiplied by the C² window
w = s³(10 − 15s + 6s²), s = x/b over the first b metres and s = (L − x)/b
over the last b, so that r, r′ and r″ start and end at zero (no step where
the wheels come onto the running surface).

Spectra (Ω_c, Ω_r in rad/m; A in m² rad/m):

* German high-speed track, low and high disturbance (as used for the ICE
  design studies and quoted e.g. by Zhai, *Vehicle–Track Coupled Dynamics*):
  S(Ω) = A Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²)), Ω_c = 0.8246, Ω_r = 0.0206,
  A = 4.032e-7 (low) and 1.080e-6 (high).
* US FRA track classes 1–6 (vertical profile):
  S(Ω) = k A_v Ω_c² / (Ω² (Ω² + Ω_c²)), k = 0.25, Ω_c = 0.8245,
  A_v = 1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339 cm² rad/m (× 1e-4 for m²).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: r(x) → (r, r′, r″) at the given positions [m, -, 1/m]; downward positive (paper Sect. 2).
Irregularity = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def smooth(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth rail: r = r′ = r″ = 0."""
    z = np.zeros(np.shape(x))
    return z, z, z


def sinusoid(amplitude: float, wavelength: float) -> Irregularity:
    """r(x) = A sin(2πx/λ) [m]."""
    k = 2 * np.pi / wavelength

    def profile(x):
        x = np.asarray(x, dtype=float)
        return amplitude * np.sin(k * x), amplitude * k * np.cos(k * x), -amplitude * k * k * np.sin(k * x)

    return profile

#: German spectra: name → (A [m² rad/m], Ω_c [rad/m], Ω_r [rad/m]).
GERMAN = {"german_low": (4.032e-7, 0.8246, 0.0206), "german_high": (1.080e-6, 0.8246, 0.0206)}
#: FRA classes: name → A_v [m² rad/m] (the tables' cm² rad/m × 1e-4); Ω_c [rad/m] and k.
FRA = {f"fra_{i}": a * 1e-4 for i, a in enumerate((1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339), start=1)}
FRA_OMEGA_C, FRA_K = 0.8245, 0.25

#: Grid spacing of the synthesised profile, as a fraction of λ_min.
GRID_PER_WAVELENGTH = 32


def spectrum(name: str, omega) -> np.ndarray:
    """One-sided PSD S(Ω) [m²/(rad/m)] of the named spectrum at Ω [rad/m]."""
    w2 = np.asarray(omega, dtype=float) ** 2
    if name in GERMAN:
        A, wc, wr = GERMAN[name]
        return A * wc * wc / ((w2 + wr * wr) * (w2 + wc * wc))
    if name in FRA:
        return FRA_K * FRA[name] * FRA_OMEGA_C ** 2 / (w2 * (w2 + FRA_OMEGA_C ** 2))
    raise ValueError(f"unknown spectrum {name!r}")


def waves(spec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ω_k [rad/m], a_k [m], φ_k [rad]) of a ``psd`` irregularity (module docstring)."""
    w_min, w_max = 2 * np.pi / spec.wavelength_max, 2 * np.pi / spec.wavelength_min
    dw = (w_max - w_min) / spec.n_waves
    omega = w_min + (np.arange(spec.n_waves) + 0.5) * dw
    amplitude = np.sqrt(2 * spectrum(spec.spectrum, omega) * dw)
    phase = np.random.default_rng(spec.seed).uniform(0.0, 2 * np.pi, spec.n_waves)
    return omega, amplitude, phase


def synthesise(spec, x: np.ndarray, block: int = 1024) -> np.ndarray:
    """The exact sum r(x) [m] of a ``psd`` irregularity at positions ``x`` (1-D) [m]."""
    omega, amplitude, phase = waves(spec)
    x = np.asarray(x, dtype=float)
    r = np.empty(x.size)
    for start in range(0, x.size, block):
        r[start:start + block] = np.cos(np.outer(x[start:start + block], omega) + phase) @ amplitude
    return r


def period_grid(spec) -> tuple[float, np.ndarray]:
    """(Δx, r) of a ``psd`` irregularity at x_j = jΔx over one period 2π/ΔΩ, j = 0 … M − 1, by one FFT.

    The frequencies are equally spaced, Ω_k = ω0 + kΔΩ with ω0 = Ω_min + ΔΩ/2, so on the grid
    Δx = 2π/(MΔΩ), r_j = Re[e^{iω0 x_j} Σ_k a_k e^{iφ_k} e^{2πi jk/M}] — an inverse DFT of length
    M ≥ 32·period/λ_min (spacing ≤ λ_min/32), equal to :func:`synthesise` to round-off.
    """
    import scipy.fft  # here, not at import: only cases with a random irregularity need it

    omega, amplitude, phase = waves(spec)
    dw = omega[1] - omega[0] if omega.size > 1 else 2 * np.pi / spec.period
    M = scipy.fft.next_fast_len(max(2 * omega.size, math.ceil(GRID_PER_WAVELENGTH * spec.period / spec.wavelength_min)))
    coefficients = np.zeros(M, dtype=complex)
    coefficients[:omega.size] = amplitude * np.exp(1j * phase)
    dx = 2 * np.pi / (M * dw)
    x = np.arange(M) * dx
    return dx, np.real(np.exp(1j * omega[0] * x) * scipy.fft.ifft(coefficients) * M)


def _window(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w(s) = s³(10 − 15s + 6s²) clipped to [0, 1], and dw/ds, d²w/ds²."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2, 60 * s * (1 - s) * (1 - 2 * s)


def _on_surface(profile: Irregularity, length: float, ramp: float) -> Irregularity:
    """``profile`` on the running surface [0, length], zero off it, tapered over ``ramp`` at both ends."""
    tol = 1e-9 * max(1.0, length)

    def r(x):
        x = np.asarray(x, dtype=float)
        inside = (x >= -tol) & (x <= length + tol)
        r0, r1, r2 = profile(np.clip(x, 0.0, length))
        if ramp > 0:
            for s, ds in ((x / ramp, 1 / ramp), ((length - x) / ramp, -1 / ramp)):
                w, w1, w2 = _window(s)
                w1, w2 = w1 * ds, w2 * ds * ds
                r0, r1, r2 = w * r0, w * r1 + w1 * r0, w * r2 + 2 * w1 * r1 + w2 * r0
        return tuple(np.where(inside, q, 0.0) for q in (r0, r1, r2))

    return r


def _spline(x: np.ndarray, r: np.ndarray) -> Irregularity:
    from scipy.interpolate import CubicSpline  # here, not at import: it costs ≈ 0.3 s of a process start

    spline = CubicSpline(x, r)
    d1, d2 = spline.derivative(1), spline.derivative(2)
    return lambda q: (spline(q), d1(q), d2(q))


def psd_samples(spec, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples (x, r) of a ``psd`` irregularity from x = 0 to just beyond ``length`` [m] (:func:`period_grid`)."""
    dx, r = period_grid(spec)
    j = np.arange(max(4, math.ceil(length / dx) + 2))
    return j * dx, r[j % r.size]


def build_irregularity(spec, length: float) -> Irregularity:
    """r(x) → (r, r′, r″) of the case's ``irregularity`` block (None: the smooth rail) on a running
    surface of ``length`` [m]."""
    if spec is None:
        return smooth
    if spec.kind == "sinusoid":
        profile = sinusoid(spec.amplitude, spec.wavelength)
    elif spec.kind == "profile":
        profile = _spline(np.array(spec.x), np.array(spec.r))
    else:
        profile = _spline(*psd_samples(spec, length))
    return _on_surface(profile, length, spec.ramp)


def shortest_wavelength(spec) -> float | None:
    """The shortest wavelength the irregularity contains [m]: λ_min, λ, or twice the smallest sample
    spacing of a measured profile; None on a smooth rail."""
    if spec is None:
        return None
    if spec.kind == "psd":
        return spec.wavelength_min
    if spec.kind == "sinusoid":
        return spec.wavelength
    return 2 * float(np.min(np.diff(spec.x)))


def describe(spec, irregularity: Irregularity, length: float) -> dict | None:
    """What the results document records of the case's ``irregularity`` block: its kind, the seed,
    spectrum and band of a synthesised one (a measured one: its sample count), and the rms of r
    (``irregularity``, as built by :func:`build_irregularity`) over the running surface [m]."""
    if spec is None:
        return None
    out = {k: v for k, v in spec.model_dump().items() if k not in ("x", "r")}
    if spec.kind == "profile":
        out["samples"] = len(spec.x)
    x = np.linspace(0.0, length, max(2, math.ceil(length / 0.01)) + 1)
    out["rms"] = float(np.sqrt(np.mean(irregularity(x)[0] ** 2)))
    return out
