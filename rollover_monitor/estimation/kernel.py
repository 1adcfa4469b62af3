"""Compiled linear algebra of one Kalman filter step (numba): the part of the EKF that numpy runs
as dozens of small-matrix calls, each costing more in call overhead than in arithmetic.

Generic, not the model: the filter (``filter.py``) computes the state propagation, F, Q, h(x) and
H as before and hands them here. These are filterpy's own equations, written once in compiled form:

* ``predict_covariance``: ``P = F P Fᵀ + Q`` (filterpy ``ExtendedKalmanFilter.predict``), then the
  filter's 1-sigma caps (congruence scaling, stays PSD) and symmetrisation;
* ``innovation``: ``P Hᵀ``, ``S = H P Hᵀ + R``, ``S⁻¹`` and the normalised innovation squared
  ``yᵀ S⁻¹ y`` (the gate);
* ``joseph_update``: ``K = P Hᵀ S⁻¹``, ``x += K y``, ``P = (I − K H) P (I − K H)ᵀ + K R Kᵀ``
  (filterpy ``ExtendedKalmanFilter.update``, Joseph form) with the gate's ``P Hᵀ`` and ``S⁻¹``;
* ``stacked_update``: the same for two measurements fused in one update (gyro and accelerometer).

``RollFilter.reference_update = True`` runs filterpy's predict and update with numpy instead;
``test/test_filter_update.py`` shows both equal within 1e-9 on the demo and the test recordings.
The node and the replay run the same functions (both through ``RollFilter``).

Compiled once per machine: ``cache=True`` keeps the machine code beside this file (or in numba's
user cache when that is not writable), and ``warm_up()`` (called when a filter is built) loads or
compiles it before the first sample, so no sample pays for compilation.
"""
from __future__ import annotations

import numpy as np
from numba import njit


# Small dense matrices (11 states, 1-6 measurements): plain loops beat a BLAS/LAPACK call here.
@njit(cache=True)
def _mm_add(A, B, C):
    """C += A B, over the non-zero elements of A (C may be a transposed view)."""
    n, k = A.shape
    m = B.shape[1]
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[p, j]


@njit(cache=True)
def _mm(A, B):
    """A B."""
    C = np.zeros((A.shape[0], B.shape[1]))
    _mm_add(A, B, C)
    return C


@njit(cache=True)
def _mmt(A, B):
    """A Bᵀ."""
    n, k = A.shape
    m = B.shape[0]
    C = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for p in range(k):
                acc += A[i, p] * B[j, p]
            C[i, j] = acc
    return C


@njit(cache=True)
def _inv(S):
    """S⁻¹ by Gauss-Jordan elimination with partial pivoting (S: a small innovation covariance).
    A singular S raises ZeroDivisionError (the filter resets on it, as on numpy's LinAlgError)."""
    m = S.shape[0]
    A = S.copy()
    Inv = np.eye(m)
    for c in range(m):
        piv = c
        big = abs(A[c, c])
        for r in range(c + 1, m):
            if abs(A[r, c]) > big:
                big = abs(A[r, c])
                piv = r
        if not big > 0.0:
            raise ZeroDivisionError('singular innovation covariance')
        if piv != c:
            for j in range(m):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
                Inv[c, j], Inv[piv, j] = Inv[piv, j], Inv[c, j]
        d = A[c, c]
        for j in range(m):
            A[c, j] /= d
            Inv[c, j] /= d
        for r in range(m):
            if r != c:
                f = A[r, c]
                if f != 0.0:
                    for j in range(m):
                        A[r, j] -= f * A[c, j]
                        Inv[r, j] -= f * Inv[c, j]
    return Inv


@njit(cache=True)
def _pht(A, H):
    """A Hᵀ over the non-zero elements of H (a measurement Jacobian is sparse): element (j, k) is
    the sum over p of H[k, p] A[j, p], in the order of p, as ``(H Aᵀ)ᵀ`` by ``_mm``."""
    C = np.zeros((A.shape[0], H.shape[0]))
    _mm_add(H, A.T, C.T)           # written transposed in place: no transposed copy
    return C


@njit(cache=True)
def predict_covariance(P, F, Q, var_cap):
    """``F P Fᵀ + Q``; variances above ``var_cap`` scaled down (P·s·sᵀ); symmetrised.

    F (the transition's Jacobian) is the identity plus a few terms, so both products run over
    its non-zero elements: ``F (F P)ᵀ`` is ``(F P Fᵀ)ᵀ`` for a symmetric P, and the result is
    symmetrised anyway."""
    Pn = _mm(F, _mm(F, P).T)
    n = Pn.shape[0]
    for i in range(n):
        for j in range(n):
            Pn[i, j] += Q[i, j]
    over = False
    for i in range(n):
        if Pn[i, i] > var_cap[i]:
            over = True
    if over:
        s = np.empty(n)
        for i in range(n):
            s[i] = np.sqrt(min(1.0, var_cap[i] / max(Pn[i, i], 1e-300)))
        for i in range(n):
            for j in range(n):
                Pn[i, j] = Pn[i, j] * s[i] * s[j]
    for i in range(n):                 # in place: (a + b) / 2 on both sides, a on the diagonal
        for j in range(i + 1, n):
            v = 0.5 * (Pn[i, j] + Pn[j, i])
            Pn[i, j] = v
            Pn[j, i] = v
    return Pn


@njit(cache=True)
def innovation(P, H, R, y):
    """(P Hᵀ, S = H P Hᵀ + R, S⁻¹, NIS = yᵀ S⁻¹ y) of innovation ``y``."""
    PHT = _pht(P, H)
    S = _mm(H, PHT)
    m = S.shape[0]
    for i in range(m):
        for j in range(m):
            S[i, j] += R[i, j]
    S_inv = _inv(S)
    nis = 0.0
    for i in range(m):
        for j in range(m):
            nis += y[i, 0] * S_inv[i, j] * y[j, 0]
    return PHT, S, S_inv, nis


@njit(cache=True)
def joseph_update(x, P, PHT, S_inv, H, R, y):
    """(x + K y, (I − K H) P (I − K H)ᵀ + K R Kᵀ) with K = P Hᵀ S⁻¹.

    The Joseph form, grouped so that no n x n product is formed: with H P = (P Hᵀ)ᵀ,
    ``A = (I − K H) P = P − K (P Hᵀ)ᵀ`` and ``A (I − K H)ᵀ + K R Kᵀ = A + (K R − A Hᵀ) Kᵀ``
    (the same expression for any K; A Hᵀ over the non-zero elements of H)."""
    K = _mm(PHT, S_inv)
    xn = _mm(K, y)
    n, m = K.shape
    for i in range(n):
        xn[i, 0] = x[i, 0] + xn[i, 0]
    A = _mmt(K, PHT)
    for i in range(n):
        for j in range(n):
            A[i, j] = P[i, j] - A[i, j]
    M = _mm(K, R)
    AHT = _pht(A, H)
    for i in range(n):
        for j in range(m):
            M[i, j] -= AHT[i, j]
    Pn = _mmt(M, K)
    for i in range(n):
        for j in range(n):
            Pn[i, j] = A[i, j] + Pn[i, j]
    return xn, Pn


@njit(cache=True)
def stacked_update(x, P, H1, R1, y1, H2, R2, y2):
    """One update with measurements 1 and 2 stacked (R block-diagonal): ``joseph_update`` of
    ``[H1; H2]``, ``diag(R1, R2)``, ``[y1; y2]``."""
    m1, m2 = H1.shape[0], H2.shape[0]
    n = H1.shape[1]
    H = np.empty((m1 + m2, n))
    H[:m1] = H1
    H[m1:] = H2
    R = np.zeros((m1 + m2, m1 + m2))
    R[:m1, :m1] = R1
    R[m1:, m1:] = R2
    y = np.empty((m1 + m2, 1))
    y[:m1] = y1
    y[m1:] = y2
    PHT, _S, S_inv, _nis = innovation(P, H, R, y)
    return joseph_update(x, P, PHT, S_inv, H, R, y)


@njit(cache=True)
def projected_variance(P, H):
    """The diagonal of ``H P Hᵀ`` (the variance of each measured quantity the state explains)."""
    m, n = H.shape
    out = np.zeros(m)
    for k in range(m):
        acc = 0.0
        for i in range(n):
            hi = H[k, i]
            if hi != 0.0:
                for j in range(n):
                    acc += hi * P[i, j] * H[k, j]
        out[k] = acc
    return out


@njit(cache=True)
def all_finite(x, P):
    """True when every element of the state and the covariance is finite."""
    for v in x.flat:
        if not np.isfinite(v):
            return False
    for v in P.flat:
        if not np.isfinite(v):
            return False
    return True


_warm = False


def warm_up() -> None:
    """Load (or compile, the first time on a machine) every kernel for the filter's array types."""
    global _warm
    if _warm:
        return
    n = 11
    x = np.zeros((n, 1))
    P = np.eye(n)
    H3 = np.zeros((3, n))
    H3[0, 0] = H3[1, 1] = H3[2, 2] = 1.0
    H1 = np.zeros((1, n))
    H1[0, 0] = 1.0
    R3, R1 = np.eye(3), np.eye(1)
    y3, y1 = np.zeros((3, 1)), np.zeros((1, 1))
    predict_covariance(P, np.eye(n), np.eye(n), np.full(n, 0.5))
    for H, R, y in ((H3, R3, y3), (H1, R1, y1)):
        PHT, _S, S_inv, _nis = innovation(P, H, R, y)
        joseph_update(x, P, PHT, S_inv, H, R, y)
    stacked_update(x, P, H3, R3, y3, H3, R3, y3)
    projected_variance(P, H3)
    all_finite(x, P)
    _warm = True
