"""The one tension solve: cable tensions t that produce a required generalised force, A t = Q.

Inverse statics (A = J^T, Q = gravity + loads), inverse dynamics and computed-torque control
(A = J_v^T, Q = -(M v_dot + c - tau_g)) all ask the same question, so they share this routine:

* one SVD of A gives the rank, the self-stress basis N (null space of A, orthonormal columns) and the
  minimum-norm solution t_p (orthogonal to N), so every solution is t = t_p + N a;
* unique tensions (no self-stress): t = t_p (least squares); ``held`` says whether Q lies in range(A);
* bilateral cables: t = t_p, the minimum-norm tensions (cables may push);
* tension-only with self-stress: the least tensions that keep every cable >= t_min (and <= t_max when
  given), min ||t_p + N a||^2 subject to the bounds, a QP in the s self-stress coordinates a, solved
  exactly as a least-distance problem (non-negative least squares, no solver tolerance; a CTC sample
  must not pay for building a program). One self-stress state (s = 1) is an interval in a, solved in
  closed form; tests hold both equal to a Clarabel program.

When the bounds cannot be met, ``feasible`` is False, the minimum-norm tensions are returned and
``limiting_cables`` names the cables that no self-stress lifts above the best reachable minimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

try:  # numba is a dependency; the module stays importable (and correct) without it
    import numba
except ImportError:  # pragma: no cover
    numba = None

from .errors import ModelError

# Singular values below RANK_RTOL x the largest count as zero (see tensdrake.statics for why 1e-9).
RANK_RTOL = 1e-9
# Equality residual below this x the load scale counts as "holds the pose".
RESIDUAL_RTOL = 1e-8


@dataclass
class Allocation:
    tensions: np.ndarray            # (n_cables,) N
    residual: float                 # ||A t - Q||
    method: str                     # "least-squares", "min-norm", "qp" or "interval"
    feasible: bool                  # A t = Q holds and t_min <= t (<= t_max) for every cable
    held: bool                      # Q lies in range(A): some tensions, of any sign, produce it
    self_stress: np.ndarray         # (n_cables, s) orthonormal basis of the null space of A
    t_min: float
    t_max: float
    best_min_tension: float | None = None                     # set when the bounds cannot be met
    limiting_cables: list[int] = field(default_factory=list)  # 1-based, set when infeasible

    @property
    def self_stress_states(self) -> int:
        return int(self.self_stress.shape[1])


def _norm(x: np.ndarray) -> float:
    """np.linalg.norm(x) (2-norm of a vector, Frobenius of a matrix), the same arithmetic without its
    argument handling."""
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


def _svd_solve(A: np.ndarray, Q: np.ndarray, rtol: float) -> tuple[np.ndarray, np.ndarray]:
    """decompose's arithmetic on a non-empty C-contiguous A (compiled when numba is there: a CTC sample
    pays numpy's call overhead, ~20 us of a ~60 us SVD of 18 x 12)."""
    U, sv, Vt = np.linalg.svd(A)
    nc = A.shape[1]
    r = 0
    if sv.size and sv[0] > 0:
        for k in range(sv.size):
            if sv[k] > rtol * sv[0]:
                r += 1
    t_p = np.zeros(nc)
    if r:
        c = (np.ascontiguousarray(U[:, :r].T) @ Q) / sv[:r]
        t_p = np.ascontiguousarray(Vt[:r].T) @ c
    return t_p, np.ascontiguousarray(Vt[r:].T)


if numba is not None:
    _svd_solve = numba.njit(cache=True, nogil=True)(_svd_solve)


def decompose(A: np.ndarray, Q: np.ndarray, rtol: float = RANK_RTOL) -> tuple[np.ndarray, np.ndarray]:
    """(t_p, N): the minimum-norm least-squares solution of A t = Q and the null-space basis of A, from
    one SVD with one rank tolerance."""
    A = np.asarray(A, float)
    nc = A.shape[1]
    if not A.size:
        return np.zeros(nc), np.eye(nc)
    return _svd_solve(np.ascontiguousarray(A), np.ascontiguousarray(Q, dtype=float), float(rtol))


def allocate(A, Q, t_min: float = 0.0, t_max: float = np.inf, bilateral: bool = False,
             rtol: float = RANK_RTOL) -> Allocation:
    """Tensions t with A t = Q (A: n x n_cables, Q: n); see the module docstring for the cases."""
    A, Q = np.asarray(A, float), np.asarray(Q, float).ravel()
    if A.ndim != 2 or Q.shape != (A.shape[0],):
        raise ValueError(f"allocate: A is {A.shape} and Q {Q.shape}; need A (n x n_cables) and Q (n,)")
    if not (np.isfinite(t_min) and t_min >= 0):
        raise ModelError(f"t_min = {t_min} N: must be finite and >= 0 (tension-only cables never push)")
    if not t_max > t_min:
        raise ModelError(f"t_max = {t_max} N must be above t_min = {t_min} N")
    t_p, N = decompose(A, Q, rtol)
    s = N.shape[1]
    residual = _norm(A @ t_p - Q)
    scale = max(_norm(Q), _norm(A) * _norm(t_p), 1e-12)
    held = residual <= RESIDUAL_RTOL * scale

    def result(t, method, best=None, limiting=()):
        # (scalar reductions, not np.all/np.linalg.norm: a CTC sample pays the Python overhead)
        lo, hi = (float(t.min()), float(t.max())) if t.size else (0.0, 0.0)
        tol = 1e-9 * max(1.0, abs(lo), abs(hi))
        ok = held and lo >= t_min - tol and hi <= t_max + tol
        return Allocation(t, residual if t is t_p else _norm(A @ t - Q), method, ok and best is None, held, N,
                          t_min, t_max, best, list(limiting))

    if bilateral or not held:
        return result(t_p, "min-norm" if s else "least-squares")
    if s == 0:
        return result(t_p, "least-squares")
    if t_p.min() >= t_min and t_p.max() <= t_max:
        return result(t_p, "qp" if s > 1 else "interval")
    t = _bounded_interval(t_p, N[:, 0], t_min, t_max) if s == 1 else _bounded_qp(t_p, N, t_min, t_max)
    if t is not None:
        return result(t, "qp" if s > 1 else "interval")
    best, limiting = best_min_tension(t_p, N)
    return result(t_p, "qp" if s > 1 else "interval", best, limiting)


def _bounded_interval(t_p: np.ndarray, n: np.ndarray, t_min: float, t_max: float) -> np.ndarray | None:
    """One self-stress state: t = t_p + a n with t_min <= t <= t_max is an interval [lo, hi] of a, and
    ||t||^2 = ||t_p||^2 + a^2 (t_p is orthogonal to n) is least at the point of it nearest 0."""
    lo, hi = -np.inf, np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        for bound, sign in ((t_min, 1.0), (t_max, -1.0)):
            if not np.isfinite(bound):
                continue
            # sign * (t_p + a n) >= sign * bound  <=>  sign * n a >= sign * (bound - t_p)
            c, d = sign * n, sign * (bound - t_p)
            pos, neg = c > 1e-14, c < -1e-14
            if np.any(~pos & ~neg & (d > 1e-9 * max(1.0, abs(bound)))):
                return None   # a cable outside the self-stress already violates the bound
            if np.any(pos):
                lo = max(lo, float(np.max(d[pos] / c[pos])))
            if np.any(neg):
                hi = min(hi, float(np.min(d[neg] / c[neg])))
    if lo > hi:
        return None
    return t_p + float(np.clip(0.0, lo, hi)) * n


def _bounded_qp(t_p: np.ndarray, N: np.ndarray, t_min: float, t_max: float) -> np.ndarray | None:
    """min ||t_p + N a||^2  s.t.  t_min <= t_p + N a <= t_max, in the self-stress coordinates a.

    N has orthonormal columns, so with c = N^T t_p (round-off: t_p is the minimum-norm solution) the
    cost is ||a + c||^2 + const: a least-distance problem min ||b|| s.t. G b >= h for b = a + c, solved
    exactly (a finite active set, no tolerance) by Lawson and Hanson's reduction to non-negative least
    squares (Solving Least Squares Problems, ch. 23): u = argmin_{u >= 0} ||[G^T; h^T] u - e_{s+1}||,
    r = [G^T; h^T] u - e_{s+1}, b = -r[:s] / r[s]; r = 0 means no feasible b. ~40 us for 23 cables, what
    a CTC sample can pay (a Clarabel program took ~450 us; tests hold the two equal)."""
    from scipy.optimize import nnls

    nc, s = N.shape
    scale = max(abs(float(t_p.max())), abs(float(t_p.min())), abs(t_min), 1.0) if nc else max(abs(t_min), 1.0)
    tp = t_p / scale                           # solve in units of the load's tension scale
    c = N.T @ tp
    base = tp - N @ c                          # t = base + N b
    G, h = N, t_min / scale - base             # N b >= t_min - base
    if np.isfinite(t_max):
        G, h = np.vstack([N, -N]), np.r_[h, base - t_max / scale]
    E = np.vstack([G.T, h[None, :]])
    f = np.zeros(s + 1)
    f[s] = 1.0
    try:
        w, _ = nnls(E, f, maxiter=50 * E.shape[1])
    except RuntimeError:                       # no convergence: report no solution, as for infeasible
        return None
    r = E @ w - f
    if not r[s] < -1e-12:                      # r = 0 (to round-off): the bounds exclude every b
        return None
    t = (base + N @ (-r[:s] / r[s])) * scale
    tol = 1e-7 * scale
    return t if bool(t.min() >= t_min - tol and t.max() <= t_max + tol) else None


def max_min_tension(t_p: np.ndarray, N: np.ndarray, upper: float = np.inf, box: float | None = None,
                    top: int | None = None) -> tuple[np.ndarray, float] | None:
    """The LP max tau s.t. tau <= t = t_p + N a <= upper (and |a_i| <= box if given; either bound keeps
    a homogeneous problem bounded; ``top``: a cable held at t = upper): (t, tau) at the optimum, or
    None if the LP has no solution."""
    from scipy.optimize import linprog

    nc, s = N.shape
    A_ub, b_ub = np.hstack([-N, np.ones((nc, 1))]), t_p          # tau - N a <= t_p
    if np.isfinite(upper):
        A_ub, b_ub = np.vstack([A_ub, np.hstack([N, np.zeros((nc, 1))])]), np.r_[b_ub, upper - t_p]
    A_eq = b_eq = None
    if top is not None:
        A_eq, b_eq = np.r_[N[top], 0.0][None, :], [upper - t_p[top]]
    bounds = [(None, None) if box is None else (-box, box)] * s + [(None, None)]
    res = linprog(np.r_[np.zeros(s), -1.0], A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds,
                  method="highs")
    if not res.success:
        return None
    return t_p + N @ res.x[:s], float(res.x[-1])


def best_min_tension(t_p: np.ndarray, N: np.ndarray) -> tuple[float, list[int]]:
    """The largest minimum tension reachable from t_p along the self-stress states, and the 1-based
    cables that sit at it (the ones that stop it rising).

    The optimal tensions are rarely unique (any self-stress that keeps the minimum at tau* is as
    good), and an LP solver returns whichever vertex its basis lands on: reading the limiting cables
    off that vertex depends on the solver version (HiGHS once returned t = 0, "limited by every
    cable"). So a second LP takes the limiting set from the relative interior of the optimal face:
    max sum(s) with t_i - tau* >= s_i, 0 <= s_i <= scale. Convexity makes the optimum give s_i > 0 to
    every cable that *any* optimal state lifts above tau*, so s_i = 0 names exactly the cables that
    no self-stress can raise: a property of the structure, not of the solver's path.
    """
    from scipy.optimize import linprog

    box = 1e3 * max(float(np.linalg.norm(t_p)), 1.0)
    best = max_min_tension(t_p, N, box=box)
    if best is None:
        return float(np.min(t_p)), [int(np.argmin(t_p)) + 1]
    t, tau = best
    nc, s = N.shape
    scale = max(float(np.max(np.abs(t))), abs(tau), 1.0)
    tol = 1e-7 * scale
    # variables (a, s): -N a + s <= t_p - tau (i.e. s <= t - tau), s in [0, scale]
    res = linprog(np.r_[np.zeros(s), -np.ones(nc)], A_ub=np.hstack([-N, np.eye(nc)]), b_ub=t_p - tau,
                  bounds=[(-box, box)] * s + [(0.0, scale)] * nc, method="highs")
    if res.success:
        return tau + 0.0, [i + 1 for i in range(nc) if res.x[s + i] <= tol]
    return tau + 0.0, [i + 1 for i in range(nc) if t[i] <= tau + tol]
