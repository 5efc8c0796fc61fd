"""Natural frequencies, Rayleigh damping (paper, eq. 20) and the frequency band of deck accelerations.

C₁ = α M + β K₁ with α = 2ζω₁ω₂/(ω₁ + ω₂), β = 2ζ/(ω₁ + ω₂), where ω₁, ω₂
(rad/s) are the first two non-zero natural circular frequencies of the bare
beam (its own stiffness K₁ and mass M, without the rail bed).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

#: Up to this many DOFs the dense eigen-solver is used (a few tens of ms).
DENSE_EIGEN_LIMIT = 800


def natural_frequencies(K: np.ndarray | sp.spmatrix, M: np.ndarray | sp.spmatrix, count: int) -> np.ndarray:
    """The lowest ``count`` natural circular frequencies ω (rad/s) of K φ = ω² M φ.

    Dense matrices (at most :data:`DENSE_EIGEN_LIMIT` DOFs): LAPACK's dense solver.  Sparse ones: shift-invert
    about σ = −1 s⁻² (so a free-free beam with rigid-body modes factorises too), or the dense solution where
    that does not converge.  Rigid-body modes come out as ω ≈ 0.
    """
    n = K.shape[0]
    count = min(count, n)
    w2 = None
    if not isinstance(K, np.ndarray) and not isinstance(M, np.ndarray) and count < n - 1:
        from scipy.sparse.linalg import ArpackNoConvergence, eigsh  # here, not at import: only long beams

        try:
            w2 = eigsh(K.tocsc(), k=count, M=M.tocsc(), sigma=-1.0, which="LM", v0=np.ones(n),
                       return_eigenvectors=False)  # fixed start: repeatable
        except ArpackNoConvergence:  # tightly clustered spectrum (a long rail on its bed)
            w2 = None
    if w2 is None:
        w2 = _dense_eigenvalues(_dense(K), _dense(M), count)
    w2 = np.sort(np.real(w2))
    return np.sqrt(np.clip(w2, 0.0, None))


def _dense(X: np.ndarray | sp.spmatrix) -> np.ndarray:
    return X if isinstance(X, np.ndarray) else X.toarray()


def _dense_eigenvalues(K: np.ndarray, M: np.ndarray, count: int) -> np.ndarray:
    """The lowest ``count`` ω² of K φ = ω² M φ (LAPACK's symmetric-definite solver)."""
    import scipy.linalg  # here, not at import: ``ttbi validate`` needs no scipy

    return scipy.linalg.eigh(K, M, eigvals_only=True, subset_by_index=[0, count - 1])


def rayleigh_coefficients(zeta: float, omegas: np.ndarray) -> tuple[float, float]:
    """(α [1/s], β [s]) of eq. 20 from the first two non-zero frequencies in ``omegas``.

    Rigid-body modes (a free-free rail) come out of the shift-invert at ~√ε ≈ 1e-8..1e-6 rad/s, not 0:
    any ω below 1e-3 of the largest in ``omegas`` (and below 1e-3 rad/s) counts as zero."""
    positive = omegas[omegas > 1e-3 * max(omegas.max(), 1.0)]
    if zeta == 0.0 or positive.size == 0:
        return 0.0, 0.0
    w1 = positive[0]
    w2 = positive[1] if positive.size > 1 else positive[0]
    return 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)


def filter_cutoff_hz(frequencies_hz) -> float:
    """f_c = max(30 Hz, 1.5 f1, f3) of a bridge with natural frequencies ``frequencies_hz`` [Hz]: the band of
    deck accelerations (EN 1990 A2.4.4.2.1(4)P), the cut-off of their low-pass filter
    (:func:`solver.post.signal.lowpass`) and the band the time step and the modal path must resolve."""
    f = np.asarray(frequencies_hz, dtype=float)
    return float(max(30.0, 1.5 * f[0], f[2] if f.size > 2 else f[-1]))
