"""The compiled arithmetic of the tension solve (:mod:`tensdrake.allocation`), small dense matrices only.

* :func:`decompose_into`: the minimum-norm least-squares solution t_p of A t = Q and an orthonormal
  basis N of the null space of A from one rank-revealing QR: Householder with column pivoting of A^T
  (A^T P = Z R, rank r where |R_kk| > rtol |R_00|), so N = Z[:, r:] and t_p = Z[:, :r] y with y the
  least-squares solution of R[:r]^T y = P^T Q (a second, unpivoted Householder QR). t_p is unique
  (the pseudo-inverse's), so it equals an SVD's to round-off; N spans the same space in another basis.
* :func:`nnls`: Lawson and Hanson's active-set non-negative least squares (Solving Least Squares
  Problems, alg. 23.10), exact after finitely many steps, no solver tolerance but round-off; what the
  least-distance problem of the tension-bounded QP reduces to.

A CTC sample calls these at 1 kHz: an 18 x 12 solve costs a few microseconds where LAPACK's SVD through
numpy took ~60 us and scipy's NNLS ~300 us.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, error_model="numpy")


@numba.njit(**_JIT)
def _householder_columns(M, ncols, rtol, pivot, perm, taus):
    """Householder QR of the first ``ncols`` columns of M (rows x cols, overwritten: R on and above the
    diagonal, the reflectors' vectors v (v[0] = 1 implied) below it, LAPACK's convention H = I - tau v
    v^T), with column pivoting by the largest remaining norm when ``pivot``; stops when the next
    pivot's norm is <= rtol x the first's. Returns the rank (the number of reflectors)."""
    rows = M.shape[0]
    kmax = min(rows, ncols)
    ref = 0.0
    for k in range(kmax):
        best, p = -1.0, k
        if pivot:
            for j in range(k, ncols):
                s = 0.0
                for i in range(k, rows):
                    s += M[i, j] * M[i, j]
                if s > best:
                    best, p = s, j
            if p != k:
                for i in range(rows):
                    M[i, k], M[i, p] = M[i, p], M[i, k]
                perm[k], perm[p] = perm[p], perm[k]
        else:
            best = 0.0
            for i in range(k, rows):
                best += M[i, k] * M[i, k]
        alpha = math.sqrt(best)
        if k == 0:
            ref = alpha
        if not alpha > rtol * ref or alpha == 0.0:
            return k
        x0 = M[k, k]
        beta = -alpha if x0 >= 0.0 else alpha
        v0 = x0 - beta
        for i in range(k + 1, rows):
            M[i, k] /= v0
        tau = (beta - x0) / beta
        taus[k] = tau
        M[k, k] = beta
        for j in range(k + 1, M.shape[1]):
            s = M[k, j]
            for i in range(k + 1, rows):
                s += M[i, k] * M[i, j]
            s *= tau
            M[k, j] -= s
            for i in range(k + 1, rows):
                M[i, j] -= s * M[i, k]
    return kmax


@numba.njit(**_JIT)
def _apply_reflectors_transposed(M, taus, r, c):
    """c <- H_{r-1} ... H_0 c = Z^T c for the reflectors stored in M's first r columns."""
    rows = M.shape[0]
    for k in range(r):
        s = c[k]
        for i in range(k + 1, rows):
            s += M[i, k] * c[i]
        s *= taus[k]
        c[k] -= s
        for i in range(k + 1, rows):
            c[i] -= s * M[i, k]


@numba.njit(**_JIT)
def _back_substitute(M, r, c, y):
    """y = R[:r, :r]^-1 c[:r] (R upper triangular, stored in M)."""
    for i in range(r - 1, -1, -1):
        s = c[i]
        for j in range(i + 1, r):
            s -= M[i, j] * y[j]
        y[i] = s / M[i, i]


@numba.njit(**_JIT)
def decompose_into(A, Q, rtol, t_out, N_out):
    """t_p (into ``t_out``, n) and the null-space basis (into the first n - r columns of ``N_out``, n x n)
    of A (m x n); returns r, the rank."""
    m, n = A.shape
    M = np.ascontiguousarray(A.T)             # n x m: a copy, factorised in place
    perm = np.arange(m)
    taus = np.zeros(max(min(n, m), 1))
    r = _householder_columns(M, m, rtol, True, perm, taus)
    # Z = H_0 ... H_{r-1} (n x n, orthogonal): its last n - r columns span the null space of A
    Z = np.eye(n)
    for k in range(r - 1, -1, -1):
        tau = taus[k]
        for j in range(n):
            s = Z[k, j]
            for i in range(k + 1, n):
                s += M[i, k] * Z[i, j]
            s *= tau
            Z[k, j] -= s
            for i in range(k + 1, n):
                Z[i, j] -= s * M[i, k]
    for i in range(n):
        for j in range(n - r):
            N_out[i, j] = Z[i, r + j]
        t_out[i] = 0.0
    if r == 0:
        return 0
    # least squares of T y = P^T Q, T = R[:r, :]^T (m x r, full column rank)
    T = np.zeros((m, r))
    for i in range(r):
        for j in range(i, m):
            T[j, i] = M[i, j]
    c = np.empty(m)
    for j in range(m):
        c[j] = Q[perm[j]]
    taus2 = np.zeros(r)
    _householder_columns(T, r, 0.0, False, perm[:0], taus2)
    _apply_reflectors_transposed(T, taus2, r, c)
    y = np.empty(r)
    _back_substitute(T, r, c, y)
    for i in range(n):
        s = 0.0
        for k in range(r):
            s += Z[i, k] * y[k]
        t_out[i] = s
    return r


@numba.njit(**_JIT)
def _passive_least_squares(E, f, cols, npass, z):
    """z = argmin ||E[:, cols[:npass]] z - f|| (dense, npass columns of full rank); into z[:npass]."""
    p = E.shape[0]
    S = np.empty((p, npass))
    for j in range(npass):
        for i in range(p):
            S[i, j] = E[i, cols[j]]
    c = f.copy()
    taus = np.zeros(max(npass, 1))
    r = _householder_columns(S, npass, 0.0, False, cols[:0], taus)
    _apply_reflectors_transposed(S, taus, r, c)
    for j in range(npass):
        z[j] = 0.0
    _back_substitute(S, r, c, z)


@numba.njit(**_JIT)
def nnls(E, f, w, max_iter):
    """Lawson-Hanson NNLS: w = argmin_{w >= 0} ||E w - f|| into ``w`` (q); returns the outer iterations
    used, or -1 if ``max_iter`` was not enough."""
    p, q = E.shape
    scale = 0.0
    for i in range(p):
        for j in range(q):
            scale = max(scale, abs(E[i, j]))
    # the dual's round-off floor: a gradient below it is zero
    tol = 10.0 * max(p, q) * 2.220446049250313e-16 * max(scale, 1.0) * max(math.sqrt(f @ f), 1.0)
    passive = np.zeros(q, dtype=np.bool_)
    cols = np.empty(q, dtype=np.int64)
    z = np.empty(q)
    res = np.empty(p)
    for j in range(q):
        w[j] = 0.0
    for it in range(max_iter):
        # the dual g = E^T (f - E w); done when no inactive variable would lower the residual
        for i in range(p):
            s = f[i]
            for j in range(q):
                s -= E[i, j] * w[j]
            res[i] = s
        best, t = tol, -1
        for j in range(q):
            if not passive[j]:
                g = 0.0
                for i in range(p):
                    g += E[i, j] * res[i]
                if g > best:
                    best, t = g, j
        if t < 0:
            return it
        passive[t] = True
        first = True
        while True:
            npass = 0
            for j in range(q):
                if passive[j]:
                    cols[npass] = j
                    npass += 1
            if npass == 0:
                break
            _passive_least_squares(E, f, cols, npass, z)
            if np.min(z[:npass]) > 0.0:
                for j in range(q):
                    w[j] = 0.0
                for k in range(npass):
                    w[cols[k]] = z[k]
                break
            # step from w towards z until the first passive variable reaches zero; it leaves the set
            alpha, leaving = math.inf, -1
            for k in range(npass):
                j = cols[k]
                if z[k] <= 0.0:
                    a = w[j] / (w[j] - z[k]) if w[j] > z[k] else 0.0
                    if a < alpha:
                        alpha, leaving = a, j
            if first and leaving == t and alpha == 0.0:
                passive[t] = False          # round-off: the variable just added cannot rise; done
                return it
            first = False
            for k in range(npass):
                j = cols[k]
                w[j] += alpha * (z[k] - w[j])
            w[leaving] = 0.0
            for j in range(q):
                if passive[j] and w[j] <= 0.0:
                    w[j] = 0.0
                    passive[j] = False
    return -1


@numba.njit(**_JIT)
def least_distance_tensions(t_p, N, t_min, t_max, t_out):
    """min ||t_p + N a||^2 subject to t_min <= t_p + N a <= t_max (t_max may be inf), into ``t_out``;
    returns True when solved, False when the bounds exclude every a (or NNLS did not finish).

    N has orthonormal columns, so with c = N^T t_p (round-off: t_p is the minimum-norm solution) the
    cost is ||a + c||^2 + const: a least-distance problem min ||b|| s.t. G b >= h for b = a + c, which
    Lawson and Hanson (ch. 23) reduce to NNLS: u = argmin_{u >= 0} ||[G^T; h^T] u - e_{s+1}||, r = [G^T;
    h^T] u - e_{s+1}, b = -r[:s] / r[s]; r = 0 means no feasible b. Solved in units of the load's tension
    scale."""
    nc, s = N.shape
    scale = max(abs(np.max(t_p)), abs(np.min(t_p)), abs(t_min), 1.0) if nc else max(abs(t_min), 1.0)
    tp = t_p / scale
    c = N.T @ tp
    base = tp - N @ c                          # t = base + N b
    upper = math.isfinite(t_max)
    ncons = 2 * nc if upper else nc
    E = np.zeros((s + 1, ncons))
    for i in range(nc):
        for k in range(s):
            E[k, i] = N[i, k]                  # N b >= t_min - base
        E[s, i] = t_min / scale - base[i]
        if upper:
            for k in range(s):
                E[k, nc + i] = -N[i, k]        # -N b >= base - t_max
            E[s, nc + i] = base[i] - t_max / scale
    f = np.zeros(s + 1)
    f[s] = 1.0
    u = np.empty(ncons)
    if nnls(E, f, u, 50 * ncons + 10) < 0:
        return False
    r = E @ u - f
    if not r[s] < -1e-12:                      # r = 0 (to round-off): the bounds exclude every b
        return False
    b = -r[:s] / r[s]
    t = (base + N @ b) * scale
    tol = 1e-7 * scale
    if not (np.min(t) >= t_min - tol and np.max(t) <= t_max + tol):
        return False
    t_out[:] = t
    return True


@numba.njit(**_JIT)
def _bounded_interval(t_p, n, t_min, t_max, t_out):
    """One self-stress state: t = t_p + a n with t_min <= t <= t_max is an interval [lo, hi] of a, and
    ||t||^2 = ||t_p||^2 + a^2 (t_p is orthogonal to n) is least at the point of it nearest 0."""
    lo, hi = -math.inf, math.inf
    for b in range(2):
        bound, sign = (t_min, 1.0) if b == 0 else (t_max, -1.0)
        if not math.isfinite(bound):
            continue
        for i in range(t_p.shape[0]):
            # sign * (t_p + a n) >= sign * bound  <=>  sign * n a >= sign * (bound - t_p)
            c, d = sign * n[i], sign * (bound - t_p[i])
            if c > 1e-14:
                lo = max(lo, d / c)
            elif c < -1e-14:
                hi = min(hi, d / c)
            elif d > 1e-9 * max(1.0, abs(bound)):
                return False   # a cable outside the self-stress already violates the bound
    if lo > hi:
        return False
    a = min(max(0.0, lo), hi)
    for i in range(t_p.shape[0]):
        t_out[i] = t_p[i] + a * n[i]
    return True


# tension_solve's method codes, in allocation.METHODS order
LEAST_SQUARES, MIN_NORM, INTERVAL, QP = 0, 1, 2, 3
RESIDUAL_RTOL = 1e-8     # equality residual below this x the load scale: "holds the pose"


@numba.njit(**_JIT)
def tension_solve(A, Q, t_min, t_max, bilateral, rtol, t_out, N_out):
    """The whole tension solve of :func:`tensdrake.allocation.allocate` (see there) but the report of an
    infeasible one: tensions into ``t_out``, the self-stress basis into N_out[:, :s]. Returns (method
    code, s, residual ||A t - Q||, held, solved): ``solved`` False when the bounds could not be met
    (t_out then holds the minimum-norm tensions)."""
    m, n = A.shape
    r = decompose_into(A, Q, rtol, t_out, N_out)
    s = n - r
    res = A @ t_out - Q
    residual = math.sqrt(res @ res)
    fro = 0.0
    for i in range(m):
        for j in range(n):
            fro += A[i, j] * A[i, j]
    scale = max(math.sqrt(Q @ Q), math.sqrt(fro) * math.sqrt(t_out @ t_out), 1e-12)
    held = residual <= RESIDUAL_RTOL * scale
    if bilateral or not held or s == 0:
        return (MIN_NORM if s else LEAST_SQUARES), s, residual, held, True
    method = QP if s > 1 else INTERVAL
    if np.min(t_out) >= t_min and np.max(t_out) <= t_max:
        return method, s, residual, held, True
    t = np.empty(n)
    if s == 1:
        ok = _bounded_interval(t_out, N_out[:, 0], t_min, t_max, t)
    else:
        ok = least_distance_tensions(t_out, np.ascontiguousarray(N_out[:, :s]), t_min, t_max, t)
    if not ok:
        return method, s, residual, held, False
    t_out[:] = t
    res = A @ t_out - Q
    return method, s, math.sqrt(res @ res), held, True
