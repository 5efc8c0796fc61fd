"""The Woodbury (fast) solution path: a constant factorisation plus a low-rank update per step.

Of the effective matrix A(t) = K(t) + c0 M(t) + c1 C(t) of eq. (1) only
the terms of the wheels change with time.  Split the DOFs into structure (s)
and vehicles (v):

    A_ss(t) = A_ss0 + Σ_h N_hᵀ g_hᵀ          (eqs. 12–14: M_rr2, C_rr1, K_rr2)
    A_sv(t) = −Σ_h κ_h N_hᵀ b_hᵀ             (eqs. 22, 24: K_rv + c1 C_rv)
    A_vs(t) = −Σ_h b_h e_hᵀ                  (eqs. 21, 23: K_vr + c1 C_vr)
    A_vv    = K_vv + c0 M_vv + c1 C_vv       (constant)

with, for wheel h at speed v and acceleration a, N_h its shape-function row,
b_h its point on the bogie (1 at y_t, ∓L_t at θ_t), κ_h = k_p + c1 c_p,
g_h = (k_p + c0 m_w + c1 c_p) N + (c_p v + m_w a + 2 c1 m_w v) N′ + m_w v² N″
and e_h = κ_h N + c_p v N′.  Eliminating the vehicles (x_v = A_vv⁻¹(r_v −
A_vs x_s)) leaves

    A_ss0 x_s + Σ_h N_hᵀ z_h = r_s + Σ_h κ_h N_hᵀ b_hᵀ A_vv⁻¹ r_v,
    z_h = g_h·x_s − Σ_k D_hk e_k·x_s,     D_hk = κ_h b_hᵀ A_vv⁻¹ b_k,

a rank-W update (W wheels on the track) of the constant, banded A_ss0.  Per
speed, A_ss0 is factorised once (banded Cholesky, DOFs numbered by station
so the band is narrow) and the rows of A_ss0⁻¹ at the running DOFs are
tabulated, each over the window where it is not negligible (:func:`inverse_rows`:
memory and time grow with the model's length, not its square); per step,
Woodbury's identity costs one banded solve, a combination of W tabulated rows
and one W×W solve.  The step loop is compiled with numba.

Hertz contact (:mod:`solver.solve.contact`): the wheelsets have their own DOFs and the rail sees only the
point forces N_hᵀ R_h, so A_ss = A_ss0 and A_vv are constant and coupled only through R.  Per step the free
structure x_s⁰ = A_ss0⁻¹ r_s (one banded solve) and the free vehicles x_v⁰ = A_vv⁻¹ (r_v + Σ e_w P_h) give
the free compressions δ⁰_h = δ0_h + x_v⁰[w_h] − N_h x_s⁰ − r_h, and with the W × W flexibility

    G_hj = N_h A_ss0⁻¹ N_jᵀ + A_vv⁻¹[w_h, w_j]

(the first term from 4 × 4 blocks of the tabulated rows at the DOFs of each pair of wheels, read again only
for the pairs of a wheel that has moved to another element; the second within a vehicle) the compressions solve
δ + G R(δ) = δ⁰ — Newton on W unknowns, J = I + G diag(dR/dδ), until no force changes by more than
1e-10 of the largest P_h; then x_s = x_s⁰ + Σ_j R_j A_ss0⁻¹N_jᵀ (the table's rows over their windows) and
x_v = x_v⁰ − Σ_j R_j A_vv⁻¹ e_w,j.  The rail's continuation beyond the modelled track is solved only near the
wheels (:func:`solved_rows`): far ahead of the train the rail is at rest, and far behind it it is clamped at rest
(:func:`_clamp_behind`; every reported peak of Example 1 changes by less than 2e-10 at the rule's steps; the
direct path solves every row, and the two agree to 1e-8, tests/solver/solve/test_paths_agree.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from solver.case.size import STEPS_PER_ELEMENT, rail_beta
from solver.model import Model
from solver.model.irregularity import Irregularity, smooth
from solver.model.kinematics import Motion, wheel_shapes
from solver.solve.contact import MAX_ITERATIONS, TOLERANCE, hertz_force, hertz_stiffness, initial_state
from solver.solve.direct import rigid_start
from solver.solve.integrators import StepRule, advance, advance_at, correction_coefficients, history_at, history_vectors
from solver.solve.states import StateHistory

if TYPE_CHECKING:
    import scipy.sparse as sp


def banded_upper(A: sp.spmatrix) -> tuple[np.ndarray, int]:
    """Upper banded storage ``ab[u + i − j, j] = A[i, j]`` (i ≤ j) of a symmetric matrix, and u."""
    A = A.tocoo()
    upper = A.col >= A.row
    i, j, x = A.row[upper], A.col[upper], A.data[upper]
    u = int((j - i).max()) if i.size else 0
    ab = np.zeros((u + 1, A.shape[0]))
    np.add.at(ab, (u + i - j, j), x)
    return ab, u


def banded_factor(A: sp.spmatrix) -> tuple[np.ndarray, int]:
    """Cholesky factor U (A = UᵀU, LAPACK) of a symmetric positive definite banded matrix, stored by rows for
    :func:`banded_solve`: ``F[i, k] = U[i, i + k]`` (k = 0..u) with the reciprocal pivot ``F[i, 0] = 1/U[i, i]``.
    Returns (F, u)."""
    import scipy.linalg  # here, not at import: the modal path needs no scipy

    ab, u = banded_upper(A)
    F = band_rows(scipy.linalg.cholesky_banded(ab, lower=False))
    F[:, 0] = 1.0 / F[:, 0]
    return F, u


def band_rows(ab: np.ndarray) -> np.ndarray:
    """Upper banded storage ``ab[u + i − j, j]`` (LAPACK's) by rows: ``X[i, k] = ab[u − k, i + k]`` (k = 0..u), zero
    past the matrix's end."""
    u, n = ab.shape[0] - 1, ab.shape[1]
    X = np.zeros((n, u + 1))
    for k in range(u + 1):
        X[: n - k, k] = ab[u - k, k:]
    return X


@njit(cache=True, fastmath=True, error_model="numpy")
def banded_solve(F: np.ndarray, u: int, b: np.ndarray, x: np.ndarray) -> None:
    """Solve Uᵀ U x = b with the row-stored banded Cholesky factor ``F`` of :func:`banded_factor`.

    ``F`` rows near the end are zero-padded, so every inner loop runs exactly u times (vectorisable)
    over a work vector with u trailing zeros.
    """
    n = b.size
    y = np.zeros(n + u)
    y[:n] = b
    for i in range(n):  # Uᵀ y = b by rows of U: y_i is final, push it into the next u entries
        yi = y[i] * F[i, 0]
        y[i] = yi
        for k in range(1, u + 1):
            y[i + k] -= F[i, k] * yi
    for i in range(n - 1, -1, -1):  # U x = y
        s = y[i]
        for k in range(1, u + 1):
            s -= F[i, k] * y[i + k]
        y[i] = s * F[i, 0]
    x[:] = y[:n]


@njit(cache=True)
def dense_solve(A: np.ndarray, b: np.ndarray) -> None:
    """Solve A x = b in place (x overwrites b, A is destroyed): Gaussian elimination, partial pivoting."""
    n = b.size
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@njit(cache=True, fastmath=True, error_model="numpy")
def band_product(MB: np.ndarray, CB: np.ndarray, u: int, hM: np.ndarray, hC: np.ndarray, out: np.ndarray) -> None:
    """out = M hM + C hC for M, C in full band storage ``B[i, k] = X[i, i − u + k]`` (zero outside X)."""
    n = out.size
    pM, pC = np.zeros(n + 2 * u), np.zeros(n + 2 * u)  # inputs padded with u zeros at both ends
    pM[u:u + n] = hM
    pC[u:u + n] = hC
    for i in range(n):
        s = 0.0
        for k in range(2 * u + 1):
            s += MB[i, k] * pM[i + k] + CB[i, k] * pC[i + k]
        out[i] = s


@njit(cache=True)
def _dot_dofs(row, dofs, x):
    s = 0.0
    for k in range(4):
        if dofs[k] >= 0:
            s += row[k] * x[dofs[k]]
    return s


@njit(cache=True)
def _scatter_dofs(value, row, dofs, x):
    for k in range(4):
        if dofs[k] >= 0:
            x[dofs[k]] += value * row[k]


@njit(cache=True)
def _axpy(a, x, y):
    """y += a x."""
    for k in range(x.size):
        y[k] += a * x[k]


@njit(cache=True, fastmath=True)
def _add_influence(data, start, lo, length, run_index, dofs, N, scale, out):
    """out += scale · A_ss0⁻¹ Nᵀ for a wheel on DOFs ``dofs`` with shape row N (uses the symmetry of A_ss0), from
    the table (:func:`inverse_rows`, its arrays) over its rows' windows; returns the columns [lo, hi) it
    touched."""
    w_lo, w_hi = out.size, 0
    for q in range(4):
        if dofs[q] >= 0:
            r = run_index[dofs[q]]
            w_lo, w_hi = min(w_lo, lo[r]), max(w_hi, lo[r] + length[r])
            f = scale * N[q]
            row, target = data[start[r]:start[r] + length[r]], out[lo[r]:lo[r] + length[r]]
            for k in range(row.size):  # (not by _axpy: multiply–adds fused as this function's fastmath allows)
                target[k] += f * row[k]
    return w_lo, max(w_lo, w_hi)


@njit(cache=True)
def _influence_rows(data, start, lo, length, run_index, dofs, N, out, window):
    """out = A_ss0⁻¹ Nᵀ (:func:`_add_influence`) over the columns ``window`` = [lo, hi) it sets (zero elsewhere;
    the previous window is cleared first)."""
    out[window[0]:window[1]] = 0.0
    window[0], window[1] = _add_influence(data, start, lo, length, run_index, dofs, N, 1.0, out)


@njit(cache=True, nogil=True)
def _march(c, t0, n_steps, v0, accel, offset, l, running_dofs, n_s, MB, CB, cb, bw, table,
           Mv, Cv, Av_inv, wheel_block, load, m_w, k_p, c_p, bogie_y, bogie_th, arm,
           Binv, D, irr, has_irr, u0, v0s, a0, U, V, A):
    """The step loop (module docstring): u, u̇, ü of every step into U, V, A (rows 0..n_steps)."""
    n = a0.size
    n_v = n - n_s
    W = offset.size
    n_el = running_dofs.shape[0]
    u, v, a = u0.copy(), v0s.copy(), a0.copy()
    hM, hC, u_eq = np.zeros(n), np.zeros(n), np.zeros(n)
    r_s, r_v, w_v = np.zeros(n_s), np.zeros(n_v), np.zeros(n_v)
    shapes, element = np.zeros((W, 3, 4)), np.zeros(W, dtype=np.int64)
    g, e = np.zeros((W, 4)), np.zeros((W, 4))
    on = np.zeros(W, dtype=np.int64)
    ZN = np.zeros((W, n_s))
    window = np.zeros((W, 2), dtype=np.int64)  # the columns where each row of ZN may be non-zero
    data, start, lo, length, run_index = table
    c0, c1 = c[4], c[5]
    U[0], V[0], A[0] = u, v, a
    for k in range(n_steps):
        t_eq = t0 + (k + c[1]) * c[0]
        x_lead = v0 * t_eq + 0.5 * accel * t_eq * t_eq
        speed = v0 + accel * t_eq
        wheel_shapes(x_lead, offset, l, n_el, shapes, element)
        history_vectors(c, u, v, a, hM, hC)
        band_product(MB, CB, bw, hM[:n_s], hC[:n_s], r_s)
        if n_v > 0:
            _block_product(Mv, hM[n_s:], r_v)
            _block_product(Cv, hC[n_s:], w_v)
            r_v += w_v
        # wheel terms of the RHS (eqs. 12–14, 21–24, 26–28) and of g_h, e_h
        n_on = 0
        for h in range(W):
            if element[h] < 0:
                continue
            on[n_on] = h
            n_on += 1
            d = running_dofs[element[h]]
            N, N1, N2 = shapes[h, 0], shapes[h, 1], shapes[h, 2]
            r0, r1, r2 = (irr[k, h, 0], irr[k, h, 1], irr[k, h, 2]) if has_irr else (0.0, 0.0, 0.0)
            NhC = _dot_dofs(N, d, hC)
            coef = (load[h] + m_w[h] * _dot_dofs(N, d, hM) + c_p[h] * NhC + 2 * m_w[h] * speed * _dot_dofs(N1, d, hC)
                    - k_p[h] * r0 - (c_p[h] * speed + m_w[h] * accel) * r1 - m_w[h] * speed * speed * r2)
            kappa = k_p[h] + c1 * c_p[h]
            for q in range(4):
                g[h, q] = ((k_p[h] + c0 * m_w[h] + c1 * c_p[h]) * N[q]
                           + (c_p[h] * speed + m_w[h] * accel + 2 * c1 * m_w[h] * speed) * N1[q]
                           + m_w[h] * speed * speed * N2[q])
                e[h, q] = kappa * N[q] + c_p[h] * speed * N1[q]
            if n_v > 0 and bogie_y[h] >= 0:  # a wheel with a bogie (not a bare axle force)
                iy, it = bogie_y[h], bogie_th[h]
                coef -= c_p[h] * (hC[n_s + iy] + arm[h] * hC[n_s + it])
                fv = -c_p[h] * NhC + k_p[h] * r0 + c_p[h] * speed * r1  # C_vr hC_s + F_v
                r_v[iy] += fv
                r_v[it] += arm[h] * fv
            _scatter_dofs(coef, N, d, r_s)
        if n_v > 0:  # condense the vehicles: r̃_s = r_s + Σ κ_h N_hᵀ b_hᵀ A_vv⁻¹ r_v
            _block_product(Av_inv, r_v, w_v)
            for i in range(n_on):
                h = on[i]
                if bogie_y[h] >= 0:
                    _scatter_dofs((k_p[h] + c1 * c_p[h]) * (w_v[bogie_y[h]] + arm[h] * w_v[bogie_th[h]]),
                                  shapes[h, 0], running_dofs[element[h]], r_s)
        banded_solve(cb, bw, r_s, u_eq[:n_s])
        if n_v > 0 and n_on > 0:  # Woodbury: (I + Q A⁻¹P) z = Q y0, x_s = y0 − A⁻¹P z
            x_s = u_eq[:n_s]
            for i in range(n_on):
                h = on[i]
                _influence_rows(data, start, lo, length, run_index, running_dofs[element[h]], shapes[h, 0], ZN[i],
                                window[i])
            cap = np.eye(n_on)
            T = np.zeros((n_on, n_on))
            z = np.zeros(n_on)
            ey = np.zeros(n_on)
            for i in range(n_on):
                h = on[i]
                d = running_dofs[element[h]]
                z[i] = _dot_dofs(g[h], d, x_s)
                ey[i] = _dot_dofs(e[h], d, x_s)
                for j in range(n_on):
                    cap[i, j] += _dot_dofs(g[h], d, ZN[j])
                    T[i, j] = _dot_dofs(e[h], d, ZN[j])
            for i in range(n_on):
                for m in range(n_on):
                    dim = D[on[i], on[m]]
                    if dim != 0.0:
                        z[i] -= dim * ey[m]
                        for j in range(n_on):
                            cap[i, j] -= dim * T[m, j]
            dense_solve(cap, z)
            for i in range(n_on):
                _axpy(-z[i], ZN[i, window[i, 0]:window[i, 1]], x_s[window[i, 0]:window[i, 1]])
            u_eq[n_s:] = w_v  # x_v = A_vv⁻¹ r_v + Σ_h A_vv⁻¹ b_h (e_h·x_s)
            for i in range(n_on):
                h = on[i]
                j = wheel_block[h]
                if j < 0:
                    continue
                ex = _dot_dofs(e[h], running_dofs[element[h]], x_s)
                for p in range(6):
                    u_eq[n_s + 6 * j + p] += Binv[h, p] * ex
        elif n_v > 0:
            u_eq[n_s:] = w_v
        advance(c, u, v, a, u_eq)
        U[k + 1], V[k + 1], A[k + 1] = u, v, a


def profile_reach(F: np.ndarray) -> np.ndarray:
    """Per row of the row-stored banded factor of :func:`banded_factor`, the last k with U[i, i + k] ≠ 0: the
    factor's profile (rail rows away from the decks reach 3 columns, not the whole band)."""
    nonzero = F[:, 1:] != 0.0
    last = F.shape[1] - 1 - np.argmax(nonzero[:, ::-1], axis=1)
    return np.where(nonzero.any(axis=1), last, 0).astype(np.int64)


@njit(cache=True, nogil=True, fastmath={"contract"})
def _rhs_forward(indptr, indices, MC, H, S, reach, y, lo, hi) -> None:
    """Uᵀ y = r in place on rows [lo, hi) (the rows before lo taken as zero), r = y + M hM + C hC (M, C side by
    side in ``MC``, hM, hC in ``H``: :func:`paired_csr`), with the scaled factor ``S`` of :func:`scaled_factor`:
    by rows of U over each row's profile (``reach``), z_i = U_ii y_i is final and pushed into the next reach[i]
    entries, and z_i/U_ii² is left for the backward pass.  Row i of the products is made when the pass reaches
    it: the products do not wait on the pass's chain, so the two overlap."""
    for i in range(lo, hi):
        s_M, s_C = 0.0, 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            s_M += MC[p, 0] * H[j, 0]
            s_C += MC[p, 1] * H[j, 1]
        z = y[i] + (s_M + s_C)
        for k in range(1, reach[i] + 1):
            y[i + k] -= S[i, k] * z
        y[i] = z * S[i, 0]


@njit(cache=True, nogil=True, fastmath={"contract"})
def _backward_advance(S, reach, y, c, u, v, a, hM, hC, lo, hi) -> None:
    """U x = y in place over each row's profile after :func:`_rhs_forward`, rows hi − 1 down to lo (the solution
    after hi taken as zero), x_i = y_i − Σ_k S[i, k] x_{i+k} (the farthest first: x_{i+1}, which the row waits
    for, comes last), each row's solution (its u at t + τΔt) then advancing that DOF's u, u̇, ü to t + Δt and
    making its history terms hM, hC for the next step (off the pass's chain, so they overlap)."""
    y[hi:hi + S.shape[1] - 1] = 0.0
    for i in range(hi - 1, lo - 1, -1):
        s = 0.0
        for k in range(reach[i], 0, -1):
            s += S[i, k] * y[i + k]
        y[i] -= s
        advance_at(c, u, v, a, i, y[i])
        history_at(c, u, v, a, hM, hC, i)


def scaled_factor(F: np.ndarray) -> np.ndarray:
    """The row-stored factor of :func:`banded_factor` scaled for the Hertz kernel's passes: S[i, k] =
    U[i, i + k]/U[i, i] (k ≥ 1) and S[i, 0] = 1/U[i, i]², so that neither pass multiplies on its chain."""
    S = F * F[:, :1]
    S[:, 0] = F[:, 0] ** 2
    return S


#: A row of A_ss0⁻¹ is kept out to where its entries have fallen below ROW_CUTOFF of its largest: beyond, the
#: kernels read zeros, which changes no result (the entries are below rounding).
ROW_CUTOFF = 1e-17


def inverse_rows(F: np.ndarray, reach: np.ndarray, dofs: np.ndarray) -> tuple:
    """Rows ``dofs`` of A⁻¹ (A symmetric: rows are columns), each over the window of columns where its entries
    exceed :data:`ROW_CUTOFF` of the row's largest (A_ss0⁻¹ decays along the structure: within metres at the
    time steps of the rules, over a bridge's length at the paper's coarse ones).  A table
    ``(data, start, lo, length, run_index)``: row r holds A⁻¹[dofs[r], lo[r] + k] at data[start[r] + k],
    k < length[r]; run_index maps a structure DOF to its row (−1: none).  Memory and time grow with the
    window, not with the model."""
    data, start, lo, length = _inverse_rows(F, reach, dofs)
    run_index = np.full(F.shape[0], -1, dtype=np.int64)
    run_index[dofs] = np.arange(dofs.size)
    return data, start, lo, length, run_index


@njit(cache=True, nogil=True)
def _inverse_rows(F, reach, dofs):
    """:func:`inverse_rows` by profile solves of unit vectors, each forward pass from its unit entry and
    stopped (like the backward pass) where the entries have stayed below the cut-off for a band's length."""
    n, u = F.shape[0], F.shape[1] - 1
    y = np.zeros(n + u)
    start, lo, length = np.zeros(dofs.size, np.int64), np.zeros(dofs.size, np.int64), np.zeros(dofs.size, np.int64)
    data = np.empty(max(1, dofs.size * min(n, 32 * u + 1)))  # grown as needed
    used = 0
    for r in range(dofs.size):
        d = dofs[r]
        y[d] = 1.0
        quiet, peak, end = 0, 0.0, n
        for i in range(d, n):  # Uᵀ y = e_d
            yi = y[i] * F[i, 0]
            y[i] = yi
            for k in range(1, reach[i] + 1):
                y[i + k] -= F[i, k] * yi
            peak = max(peak, abs(yi))
            quiet = quiet + 1 if abs(yi) <= ROW_CUTOFF * peak else 0
            if quiet > u:
                end = i + 1
                break
        y[end:end + u] = 0.0
        quiet, peak, first = 0, 0.0, 0
        for i in range(end - 1, -1, -1):  # U x = y
            s = y[i]
            for k in range(1, reach[i] + 1):
                s -= F[i, k] * y[i + k]
            y[i] = s * F[i, 0]
            peak = max(peak, abs(y[i]))
            quiet = quiet + 1 if abs(y[i]) <= ROW_CUTOFF * peak else 0
            if quiet > u and i <= d:  # (past the row's peak, which is at d)
                first = i
                break
        if used + end - first > data.size:
            grown = np.empty(max(2 * data.size, used + end - first))
            grown[:used] = data[:used]
            data = grown
        start[r], lo[r], length[r] = used, first, end - first
        data[used:used + end - first] = y[first:end]
        used += end - first
        y[first:end + u] = 0.0
    return data[:used].copy(), start, lo, length


def paired_csr(X: sp.spmatrix, Y: sp.spmatrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X and Y on the union of their sparsity patterns, for :func:`_rhs_forward`: (indptr, indices, values) with
    values[p] = (X's, Y's) side by side (zeros where one of them has none), as the kernel keeps the vectors they
    multiply (one cache line brings both)."""
    pattern = (abs(X) + abs(Y)).tocsr()
    pattern.sort_indices()
    rows = np.repeat(np.arange(pattern.shape[0]), np.diff(pattern.indptr))
    values = np.stack([np.asarray(Z.tocsr()[rows, pattern.indices]).ravel() for Z in (X, Y)], axis=1)
    return pattern.indptr.astype(np.int64), pattern.indices.astype(np.int64), values


@njit(cache=True)
def _table_block(data, start, lo, length, run_index, d_i, d_j, out):
    """out[p, q] = A_ss0⁻¹[d_i[p], d_j[q]] from the table of :func:`inverse_rows` (its arrays; the rows at d_j,
    read at the columns d_i; zero at fixed DOFs and outside a row's window).  Returns whether any entry was
    inside a window (two wheels far apart: none, and their flexibility is zero)."""
    out[:, :] = 0.0
    inside = False
    for q in range(4):
        if d_j[q] >= 0:
            r = run_index[d_j[q]]
            for p in range(4):
                k = d_i[p] - lo[r]
                if d_i[p] >= 0 and 0 <= k < length[r]:
                    out[p, q] = data[start[r] + k]
                    inside = True
    return inside


@njit(cache=True)
def _block_entry(N_i, N_j, B):
    """N_i B N_jᵀ for a 4 × 4 block B of A_ss0⁻¹ (:func:`_table_block`)."""
    s = 0.0
    for q in range(4):
        for p in range(4):
            s += N_i[p] * N_j[q] * B[p, q]
    return s


@njit(cache=True)
def _block_product(blocks, x, out):
    """out = blockdiag(blocks) x for (n_blocks, nb, nb) vehicle blocks."""
    nb = blocks.shape[1]
    for j in range(blocks.shape[0]):
        for p in range(nb):
            s = 0.0
            for q in range(nb):
                s += blocks[j, p, q] * x[nb * j + q]
            out[nb * j + p] = s


@njit(cache=True, nogil=True)
def _march_hertz(c, t0, n_steps, v0, accel, offset, l, running_dofs, n_s, MC_csr, A_rows, S, reach, table, solved,
                 Mv, Cv, Av_inv, wheel_block, wheelset, load, G, delta0, irr, has_irr, tol, u0, v0s, a0,
                 keep, r_rec, U, V, A, R_rec):
    """The step loop with Hertz contact (module docstring): u, u̇, ü of the DOFs ``keep`` at every step into
    U, V, A, and the contact force of every wheel at every step (from the state then, r_rec the irregularity
    under each wheel) into R_rec.  ``S`` is A_ss0's scaled factor (:func:`scaled_factor`), ``A_rows`` A_ss0 by
    rows (:func:`band_rows`).  Each step solves the structure DOFs of :func:`solved_rows` (``solved``: its arrays):
    ahead of them the rail is at rest, behind them it is clamped at rest (:func:`_clamp_behind`, which re-makes
    rows of ``S``).  Returns the number of steps whose Newton iteration did not converge."""
    n = a0.size
    n_v = n - n_s
    nb = Mv.shape[1] if Mv.shape[0] > 0 else 1
    W = offset.size
    n_el = running_dofs.shape[0]
    u, v, a = u0.copy(), v0s.copy(), a0.copy()
    H = np.zeros((n, 2))  # the history terms hM, hC side by side (:func:`_rhs_forward`)
    hM, hC = H[:, 0], H[:, 1]
    r_v, w_v, x_v = np.zeros(n_v), np.zeros(n_v), np.zeros(n_v)  # x_v: the vehicles at t + τΔt
    u_band = S.shape[1] - 1
    x_free, x_contact = np.zeros(n_s + u_band), np.zeros(n_s)
    shapes, element = np.zeros((W, 3, 4)), np.zeros(W, dtype=np.int64)
    hz = np.zeros(W, dtype=np.int64)  # the wheels on Hertz springs
    n_hz = 0
    for h in range(W):
        if wheelset[h] >= 0:
            hz[n_hz] = h
            n_hz += 1
    Gf = np.zeros((n_hz, n_hz))
    blocks = np.zeros((n_hz, n_hz, 4, 4))  # A_ss0⁻¹ at the DOFs of wheels i, j: refreshed as a wheel changes element
    block_element = np.full(n_hz, -2, dtype=np.int64)  # the element each wheel's blocks were read at
    moved = np.zeros(n_hz, dtype=np.bool_)
    coupled = np.zeros((n_hz, n_hz), dtype=np.bool_)  # blocks[i, j] has an entry inside the table's windows
    data, start, lo, length, run_index = table
    element_lo, element_hi, track_lo, track_hi, behind, ahead = solved
    dx = correction_coefficients(c)  # the state and history terms per unit of x_contact
    row_lo, row_hi = 0, 0  # the rows solved: never again those left behind, always the modelled track's
    U_cut = np.zeros_like(S)  # the factor's rows re-made at a cut (:func:`_clamp_behind`)
    d_free, delta, R, kH = np.zeros(n_hz), np.zeros(n_hz), np.zeros(n_hz), np.zeros(n_hz)
    for i in range(n_hz):
        delta[i] = delta0[hz[i]]
    failed = 0
    _record(u, v, a, keep, t0, v0, accel, offset, l, running_dofs, n_s, wheelset, load, G, delta0, r_rec[0],
            shapes, element, U[0], V[0], A[0], R_rec[0])
    history_vectors(c, u, v, a, hM, hC)  # then each step's backward pass makes the next step's
    for k in range(n_steps):
        t_eq = t0 + (k + c[1]) * c[0]
        x_lead = v0 * t_eq + 0.5 * accel * t_eq * t_eq
        wheel_shapes(x_lead, offset, l, n_el, shapes, element)
        e_lo, e_hi = track_lo, track_hi
        for h in range(W):
            if element[h] >= 0:
                e_lo, e_hi = min(e_lo, element[h] - behind), max(e_hi, element[h] + ahead)
        cut = max(row_lo, element_lo[max(e_lo, 0)])
        if cut > row_lo:
            _clamp_behind(A_rows, S, reach, u, v, a, hM, hC, row_lo, cut, U_cut)
            row_lo = cut
        row_hi = max(row_hi, element_hi[min(e_hi, n_el - 1)] + 1)
        x_free[row_lo:row_hi + u_band] = 0.0
        for h in range(W):  # bare axle forces: P_h on the rail
            if wheelset[h] < 0 and element[h] >= 0:
                _scatter_dofs(load[h], shapes[h, 0], running_dofs[element[h]], x_free)
        # the free structure x_free = A_ss0⁻¹ r_s (r_s = M hM + C hC + the axle forces, each row made as the forward
        # pass reaches it), each row advanced in time as the backward pass makes it; after Newton, the contact
        # forces' part Σ_j R_j A_ss0⁻¹ N_jᵀ from the table's rows over their windows, added as a correction
        _rhs_forward(MC_csr[0], MC_csr[1], MC_csr[2], H, S, reach, x_free, row_lo, row_hi)
        _backward_advance(S, reach, x_free, c, u, v, a, hM, hC, row_lo, row_hi)
        if n_v > 0:
            _block_product(Mv, hM[n_s:], r_v)
            _block_product(Cv, hC[n_s:], w_v)
            r_v += w_v
            for i in range(n_hz):
                r_v[wheelset[hz[i]]] += load[hz[i]]
            _block_product(Av_inv, r_v, w_v)
            x_v[:] = w_v
        for i in range(n_hz):  # free compressions and the flexibility G
            h = hz[i]
            r0 = irr[k, h, 0] if has_irr else 0.0
            d_free[i] = delta0[h] + x_v[wheelset[h]] - r0
            if element[h] >= 0:
                d_free[i] -= _dot_dofs(shapes[h, 0], running_dofs[element[h]], x_free)
        for i in range(n_hz):
            moved[i] = element[hz[i]] != block_element[i]
            block_element[i] = element[hz[i]]
        for j in range(n_hz):  # the blocks of the wheels that moved to another element (A_ss0⁻¹ is symmetric)
            if not moved[j] or element[hz[j]] < 0:
                continue
            for i in range(n_hz):
                if element[hz[i]] >= 0 and (i >= j or not moved[i]):
                    coupled[i, j] = coupled[j, i] = _table_block(data, start, lo, length, run_index,
                                                                 running_dofs[element[hz[i]]],
                                                                 running_dofs[element[hz[j]]], blocks[i, j])
                    blocks[j, i] = blocks[i, j].T
        for j in range(n_hz):  # G is symmetric (A_ss0⁻¹ and A_vv⁻¹ are): its lower triangle, mirrored
            hj = hz[j]
            for i in range(j, n_hz):
                h = hz[i]
                g = 0.0
                if element[h] >= 0 and element[hj] >= 0 and coupled[i, j]:
                    g = _block_entry(shapes[h, 0], shapes[hj, 0], blocks[i, j])
                b = wheel_block[h]
                if wheel_block[hj] == b:
                    g += Av_inv[b, wheelset[h] - nb * b, wheelset[hj] - nb * b]
                Gf[i, j] = Gf[j, i] = g
        converged = False
        for _ in range(MAX_ITERATIONS):  # Newton on δ + G R(δ) = δ⁰
            for i in range(n_hz):
                R[i] = hertz_force(delta[i], G[hz[i]])
                kH[i] = hertz_stiffness(delta[i], G[hz[i]])
            J = np.eye(n_hz)
            res = np.zeros(n_hz)
            for i in range(n_hz):
                res[i] = d_free[i] - delta[i]
                for j in range(n_hz):
                    J[i, j] += Gf[i, j] * kH[j]
                    res[i] -= Gf[i, j] * R[j]
            dense_solve(J, res)
            change = 0.0
            for i in range(n_hz):
                delta[i] += res[i]
                f = hertz_force(delta[i], G[hz[i]])
                change = max(change, abs(f - R[i]))
                R[i] = f
            if change <= tol:
                converged = True
                break
        if not converged:
            failed += 1
        span_lo, span_hi = n_s, 0  # x_contact = Σ_j R_j A_ss0⁻¹ N_jᵀ over [span_lo, span_hi)
        for i in range(n_hz):
            h = hz[i]
            if element[h] >= 0 and R[i] != 0.0:
                lo_i, hi_i = _add_influence(data, start, lo, length, run_index, running_dofs[element[h]],
                                            shapes[h, 0], R[i], x_contact)
                span_lo, span_hi = min(span_lo, lo_i), max(span_hi, hi_i)
        c_lo = max(span_lo, row_lo)
        c_hi = max(min(span_hi, row_hi), c_lo)
        x_c = x_contact[c_lo:c_hi]
        _axpy(dx[0], x_c, u[c_lo:c_hi])
        _axpy(dx[1], x_c, v[c_lo:c_hi])
        _axpy(dx[2], x_c, a[c_lo:c_hi])
        _axpy(dx[3], x_c, hM[c_lo:c_hi])
        _axpy(dx[4], x_c, hC[c_lo:c_hi])
        x_contact[span_lo:span_hi] = 0.0
        for i in range(n_hz):
            h = hz[i]
            b = wheel_block[h]
            col = wheelset[h] - nb * b
            for p in range(nb):
                x_v[nb * b + p] -= R[i] * Av_inv[b, p, col]
        advance(c, u[n_s:], v[n_s:], a[n_s:], x_v)
        history_vectors(c, u[n_s:], v[n_s:], a[n_s:], hM[n_s:], hC[n_s:])
        _record(u, v, a, keep, t0 + (k + 1) * c[0], v0, accel, offset, l, running_dofs, n_s, wheelset, load, G,
                delta0, r_rec[k + 1], shapes, element, U[k + 1], V[k + 1], A[k + 1], R_rec[k + 1])
    return failed


#: Rows of the factor re-made at a cut agree with those it had when CUT_AGREEMENT × the row's largest entry bounds
#: every change (LAPACK's rows and the recursion's differ by up to 1e-12 of it where the rows have converged).
CUT_AGREEMENT = 1e-11


@njit(cache=True, nogil=True)
def _clamp_behind(A_rows, S, reach, u, v, a, hM, hC, lo, cut, U_cut):
    """Clamp the rows [lo, cut), which the passes leave from now on, at rest: their state and history terms set to
    zero, and the rows of the scaled factor ``S`` from ``cut`` on re-made as those of A_ss0[cut:, cut:] (Cholesky,
    row by row over the profile ``reach``, in ``U_cut``) until they agree with the rows ``S`` had (the factor of
    the matrix before the cut: a cut's effect on the factor decays along the band).

    Passes that merely start at ``cut`` with the rows of the whole matrix's factor solve the Schur complement
    A22 − A21 A11⁻¹ A12 instead, the rows behind condensed into the solved ones: those rows then respond within
    each step and are thrown away after it, and the discarded response feeds energy back into the rail (Example
    1's default model with 0.375 m rail elements and 20 steps per element diverged at 150 m/s)."""
    for i in range(lo, cut):
        u[i] = v[i] = a[i] = hM[i] = hC[i] = 0.0
    n, w = S.shape[0], S.shape[1] - 1
    agreeing = 0
    for i in range(cut, n):
        d = A_rows[i, 0]
        for k in range(max(cut, i - w), i):
            if i - k <= reach[k]:
                d -= U_cut[k, i - k] * U_cut[k, i - k]
        U_ii = np.sqrt(d)
        U_cut[i, 0] = U_ii
        for m in range(1, reach[i] + 1):
            j = i + m
            x = A_rows[i, m]
            for k in range(max(cut, j - w), i):
                if j - k <= reach[k]:
                    x -= U_cut[k, i - k] * U_cut[k, j - k]
            U_cut[i, m] = x / U_ii
        before = 1.0 / np.sqrt(S[i, 0])  # U_ii of the rows S had
        change, scale = abs(before - U_ii), U_ii
        for m in range(1, reach[i] + 1):
            change = max(change, abs(S[i, m] * before - U_cut[i, m]))
            scale = max(scale, abs(U_cut[i, m]))
        S[i, 0] = 1.0 / (U_ii * U_ii)
        for m in range(1, reach[i] + 1):
            S[i, m] = U_cut[i, m] / U_ii
        agreeing = agreeing + 1 if change <= CUT_AGREEMENT * scale else 0
        if agreeing > w:
            break


@njit(cache=True)
def _record(u, v, a, keep, t, v0, accel, offset, l, running_dofs, n_s, wheelset, load, G, delta0, r, shapes,
            element, U, V, A, R):
    """The kept DOFs of the state at t, and every wheel's contact force then (P_h for bare axle forces)."""
    for i in range(keep.size):
        U[i], V[i], A[i] = u[keep[i]], v[keep[i]], a[keep[i]]
    wheel_shapes(v0 * t + 0.5 * accel * t * t, offset, l, running_dofs.shape[0], shapes, element)
    for h in range(offset.size):
        if wheelset[h] < 0:
            R[h] = load[h]
            continue
        d = delta0[h] + u[n_s + wheelset[h]] - r[h]
        if element[h] >= 0:
            d -= _dot_dofs(shapes[h, 0], running_dofs[element[h]], u)
        R[h] = hertz_force(d, G[h])


#: The rail's continuation is left at rest where a wheel's effect on it has decayed by e^−QUIET_DECAY (< 1e-13).
QUIET_DECAY = 30.0


def solved_rows(model: Model, slowest: float, fastest: float, dt: float) -> tuple:
    """Which structure rows the Hertz kernel solves at a step of ``dt`` [s], the train at ``slowest`` to
    ``fastest`` [m/s]: those of the modelled track always, and of the rail's continuation (the rail on its bed
    over rigid ground, beyond the modelled track) those within ``ahead`` running elements of the decks' ends, in
    front of the leading wheel, and ``behind`` behind the last one.  Beyond, the continuation is at rest (clamped
    there once the train has left it):

    * ahead, a wheel's (or a deck end's) deflection of the rail decays as e^−β x, β = β_r √(1 − (v/v_cr)²) (the
      rail on its bed, v_cr = (4 k_rb E_r I_r / m_r²)^¼), so ahead = QUIET_DECAY/β;
    * behind, the wake of the passage decays in time at c_rb/(2 m_r) (the rail's own damping left out), so
      behind = max(ahead, v · QUIET_DECAY · 2 m_r / c_rb);
    * both times n_e/STEPS_PER_ELEMENT where the steps are finer than the contact rule's, n_e = l_r/(v Δt) steps
      per rail element at the slowest: the waves the wheels' crossing of rail nodes sends along the rail above
      its cut-off frequency (at v/l_r) travel further than the static decay, the less the integrator damps them,
      i.e. the more steps it takes per element.

    (e^−30 ≈ 1e-13; what is cut of those waves moves Example 1's peaks by less than 2e-10 at the rule's steps
    and by less than 3e-9 at 2× and 4× them, where the distances without the factor moved them by 2e-6.)  Without
    a bed, without its damping, from 0.9 v_cr, or where the rows kept do not reach past the decks' DOFs, every row
    is solved.  Returns the kernel's arrays (lowest and highest structure DOF of each running element, the first
    and last running element always solved, behind, ahead)."""
    element_hi = model.running_dofs.max(axis=1)  # (fixed DOFs are −1)
    element_lo = np.where(model.running_dofs >= 0, model.running_dofs, np.iinfo(np.int64).max).min(axis=1)
    n_el = model.running_dofs.shape[0]
    first = int(round(-model.running_start / model.l_run))
    last = min(n_el - 1, first + int(round(model.case.model_length / model.l_run)) - 1)
    track = model.case.track
    beta = rail_beta(model.case)
    every_row = element_lo, element_hi, first, last, n_el, n_el
    if track is None or beta == 0 or track.bed.damping == 0:
        return every_row
    m_r = track.rail.mass_per_length
    v_cr = (4 * track.bed.stiffness * track.rail.E * track.rail.I / m_r ** 2) ** 0.25
    if fastest >= 0.9 * v_cr:
        return every_row
    waves = max(1.0, model.l_run / (slowest * dt * STEPS_PER_ELEMENT))
    ahead_m = waves * QUIET_DECAY / (beta * np.sqrt(1 - (fastest / v_cr) ** 2))
    behind_m = max(ahead_m, waves * fastest * QUIET_DECAY * 2 * m_r / track.bed.damping)
    ahead, behind = (min(n_el, int(np.ceil(x / model.l_run))) for x in (ahead_m, behind_m))
    deck = np.concatenate([e.own for e in model.elements if e.beam > 0])
    deck_lo, deck_hi = deck[deck >= 0].min(), deck.max()
    first = max(0, min(first, int(np.argmax(element_hi >= deck_lo)) - ahead))
    last = min(n_el - 1, max(last, int(np.flatnonzero(element_lo <= deck_hi)[-1]) + ahead))
    if element_lo[first] > deck_lo or element_hi[last] < deck_hi:
        return every_row
    return element_lo, element_hi, first, last, behind, ahead


def running_table(model: Model, F: np.ndarray, reach: np.ndarray) -> tuple:
    """The table of :func:`inverse_rows` at the structure DOFs of the running surface (an empty one without
    vehicle DOFs: bare axle forces need none), from A_ss0's row-stored factor ``F`` and its profile ``reach``."""
    running = np.unique(model.running_dofs[model.running_dofs >= 0])
    if model.vehicles.n_dof == 0:
        running = running[:0]
    return inverse_rows(F, reach, running)


def vehicle_inverse(model: Model, c0: float, c1: float) -> np.ndarray:
    """A_vv⁻¹ = (K_vj + c0 M_vj + c1 C_vj)⁻¹ of every vehicle block (the empty blocks where there are none)."""
    veh = model.vehicles
    return np.linalg.inv(veh.blocks_K + c0 * veh.blocks_M + c1 * veh.blocks_C) if veh.n_dof else veh.blocks_M


class SpeedFactors:
    """What the kernel needs that depends on Δt (one per speed): the banded factor of A_ss0, the rows
    of A_ss0⁻¹ at the running DOFs (:func:`running_table`), and the condensed vehicle terms A_vv⁻¹, A_vv⁻¹ b_h
    and D_hk."""

    def __init__(self, model: Model, rule: StepRule):
        c = rule.coefficients
        c0, c1 = c[4], c[5]
        A_ss0 = (model.K_s + c0 * model.M_s + c1 * model.C_s).tocsr()
        self.cholesky, self.bandwidth = banded_factor(A_ss0)
        self.table = running_table(model, self.cholesky, profile_reach(self.cholesky))
        veh = model.vehicles
        has_veh = veh.n_dof > 0
        self.Mv, self.Cv = veh.blocks_M, veh.blocks_C
        self.Av_inv = vehicle_inverse(model, c0, c1)
        W = veh.n_wheels
        self.wheel_block = veh.wheel_block  # the vehicle block of each wheel, −1 without one
        self.Binv = np.zeros((W, 6))
        self.D = np.zeros((W, W))
        if has_veh:
            B = np.zeros((veh.n_dof, W))  # columns b_h: 1 at y_t, ∓L_t at θ_t (none for bare axle forces)
            sprung = np.flatnonzero(veh.bogie_y >= 0)
            B[veh.bogie_y[sprung], sprung] = 1.0
            B[veh.bogie_theta[sprung], sprung] = veh.arm[sprung]
            Binv = np.concatenate([self.Av_inv[j] @ B[6 * j:6 * j + 6] for j in range(self.Av_inv.shape[0])])
            for h in sprung:
                j = self.wheel_block[h]
                self.Binv[h] = Binv[6 * j:6 * j + 6, h]
            self.D = (veh.k_p + c1 * veh.c_p)[:, None] * (B.T @ Binv)


def full_band(X: sp.spmatrix, u: int) -> np.ndarray:
    """Full band storage ``B[i, k] = X[i, i − u + k]`` (k = 0..2u) of a matrix of half-bandwidth ≤ u."""
    X = X.tocoo()
    B = np.zeros((X.shape[0], 2 * u + 1))
    np.add.at(B, (X.row, X.col - X.row + u), X.data)
    return B


def march_woodbury(model: Model, motion: Motion, rule: StepRule, n_steps: int,
                     irregularity: Irregularity = smooth, pre_steps: int = 0) -> StateHistory:
    """Integrate eq. (1) with the constant factorisation and a rank-W update per step (after ``pre_steps``
    steps of pre-roll, which the history leaves out)."""
    if model.case.hertz:
        return _march_woodbury_hertz(model, motion, rule, n_steps, irregularity, pre_steps)
    f = SpeedFactors(model, rule)
    veh = model.vehicles
    t0, n_all = -pre_steps * rule.dt, pre_steps + n_steps
    history = StateHistory.empty(n_all, model.n_dof, rule.dt)
    irr, has_irr = _wheel_irregularity(model, motion, rule, n_all, irregularity, t0)
    MB, CB = model.cached(f"mass_damping_band_{f.bandwidth}",
                          lambda: (full_band(model.M_s, f.bandwidth), full_band(model.C_s, f.bandwidth)))
    u0, v0, a0 = rigid_start(model, motion, irregularity, t0)
    _march(rule.coefficients, t0, n_all, motion.v0, motion.a, model.running_offset, model.l_run, model.running_dofs,
           model.n_structure, MB, CB, f.cholesky, f.bandwidth, f.table,
           f.Mv, f.Cv, f.Av_inv, f.wheel_block, veh.load, veh.m_w, veh.k_p, veh.c_p, veh.bogie_y, veh.bogie_theta,
           veh.arm, f.Binv, f.D, irr, has_irr, u0, v0, a0, history.U, history.V, history.A)
    return history.after(pre_steps)


def _wheel_irregularity(model: Model, motion: Motion, rule: StepRule, n_steps: int, irregularity: Irregularity,
                        t0: float):
    """(r, r′, r″) under every wheel at every step's t_eq from ``t0``: (n_steps, W, 3), or a (1, W, 3) dummy
    when smooth."""
    veh = model.vehicles
    if irregularity is smooth:
        return np.zeros((1, veh.n_wheels, 3)), False
    t_eq = t0 + (np.arange(n_steps) + rule.tau) * rule.dt
    return np.stack(irregularity(motion.position(t_eq)[:, None] + veh.offset[None, :]), axis=-1), True


def _march_woodbury_hertz(model: Model, motion: Motion, rule: StepRule, n_steps: int,
                          irregularity: Irregularity, pre_steps: int) -> StateHistory:
    """:func:`march_woodbury` with Hertz contact (module docstring)."""
    c = rule.coefficients
    c0, c1 = c[4], c[5]
    veh = model.vehicles
    A_ss0 = (model.K_s + c0 * model.M_s + c1 * model.C_s).tocsr()
    F, _ = banded_factor(A_ss0)
    reach = profile_reach(F)
    table = running_table(model, F, reach)
    A_rows = band_rows(banded_upper(A_ss0)[0])
    Av_inv = vehicle_inverse(model, c0, c1)
    t0, n_all = -pre_steps * rule.dt, pre_steps + n_steps
    irr, has_irr = _wheel_irregularity(model, motion, rule, n_all, irregularity, t0)
    MC_csr = model.cached("paired_mass_damping", lambda: paired_csr(model.M_s, model.C_s))
    u0, v0, a0 = initial_state(model, motion, irregularity, t0)
    keep = model.recorded_dofs()
    columns = np.full(model.n_dof, -1, dtype=np.int64)
    columns[keep] = np.arange(keep.size)
    history = StateHistory.empty(n_all, keep.size, rule.dt)
    history.columns, history.contact = columns, np.zeros((n_all + 1, veh.n_wheels))
    t_rec = t0 + np.arange(n_all + 1) * rule.dt
    r_rec = np.ascontiguousarray(np.broadcast_to(
        irregularity(motion.position(t_rec)[:, None] + veh.offset[None, :])[0], (n_all + 1, veh.n_wheels)))
    G = veh.hertz_G if veh.hertz_G is not None else np.zeros(veh.n_wheels)
    start, end = motion.speed(t0), motion.speed(t0 + n_all * rule.dt)
    speeds = (min(start, end), max(start, end))
    failed = _march_hertz(c, t0, n_all, motion.v0, motion.a, model.running_offset, model.l_run, model.running_dofs,
                          model.n_structure, MC_csr, A_rows, scaled_factor(F), reach, table,
                          solved_rows(model, *speeds, rule.dt),
                          veh.blocks_M, veh.blocks_C, Av_inv,
                          veh.wheel_block, veh.wheelset, veh.load, G, veh.delta0, irr, has_irr,
                          TOLERANCE * veh.load.max(), u0, v0, a0, keep, r_rec, history.U, history.V, history.A,
                          history.contact)
    if failed:
        raise RuntimeError(f"Hertz contact: Newton did not converge in {failed} steps")
    return history.after(pre_steps)
