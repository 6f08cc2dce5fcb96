"""The one tension solve: cable tensions t that produce a required generalised force, A t = Q.

Inverse statics (A = J^T, Q = gravity + loads), inverse dynamics and computed-torque control
(A = J_v^T, Q = -(M v_dot + c - tau_g)) all ask the same question, so they share this routine:

* one rank-revealing QR of A (compiled: :mod:`tensdrake.allocation_kernels`) gives the rank, the
  self-stress basis N (null space of A, orthonormal columns) and the minimum-norm solution t_p
  (orthogonal to N), so every solution is t = t_p + N a;
* unique tensions (no self-stress): t = t_p (least squares); ``held`` says whether Q lies in range(A);
* bilateral cables: t = t_p, the minimum-norm tensions (cables may push);
* tension-only with self-stress: the least tensions that keep every cable >= t_min (and <= t_max when
  given), min ||t_p + N a||^2 subject to the bounds, a QP in the s self-stress coordinates a, solved
  exactly as a least-distance problem (a compiled non-negative least squares, no solver tolerance; a CTC
  sample must not pay for building a program). One self-stress state (s = 1) is an interval in a, solved in
  closed form; tests hold both equal to a Clarabel program.

When the bounds cannot be met, ``feasible`` is False, the minimum-norm tensions are returned and
``limiting_cables`` names the cables that no self-stress lifts above the best reachable minimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog

from . import allocation_kernels as kernels
from .allocation_kernels import RESIDUAL_RTOL, decompose_into, least_distance_tensions, tension_solve  # noqa: F401
from .errors import ModelError

# Singular values below RANK_RTOL x the largest count as zero (see tensdrake.statics for why 1e-9).
RANK_RTOL = 1e-9
METHODS = ("least-squares", "min-norm", "interval", "qp")   # tension_solve's codes


@dataclass
class Allocation:
    """The result of :func:`allocate`.

    Args:
        tensions: t, (n_cables,), N.
        residual: the 2-norm of A t - Q (Q's unit).
        method: ``least-squares``, ``min-norm``, ``qp`` or ``interval``.
        feasible: A t = Q holds and t_min <= t (<= t_max) for every cable.
        held: Q lies in range(A): some tensions, of any sign, produce it.
        self_stress: N, (n_cables, s), an orthonormal basis of the null space of A.
        t_min: the least tension asked for, N.
        t_max: the largest, N.
        best_min_tension: the best reachable minimum tension, N (set when the bounds cannot be met).
        limiting_cables: the cables that no self-stress lifts above it, 1-based (set when infeasible).
    """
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
        """s, the number of self-stress states."""
        return int(self.self_stress.shape[1])


def _norm(x: np.ndarray) -> float:
    """np.linalg.norm(x) (2-norm of a vector, Frobenius of a matrix), the same arithmetic without its
    argument handling."""
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


def decompose(A: np.ndarray, Q: np.ndarray, rtol: float = RANK_RTOL) -> tuple[np.ndarray, np.ndarray]:
    """(t_p, N): the minimum-norm least-squares solution of A t = Q and the null-space basis of A, from
    one rank-revealing QR with one rank tolerance (pivots below ``rtol`` x the first count as zero).

    Args:
        A: (n, n_cables).
        Q: (n,).
        rtol: the rank tolerance.

    Returns:
        ``(t_p, N)``: (n_cables,) and (n_cables, s).
    """
    A = np.asarray(A, float)
    nc = A.shape[1]
    if not A.size:
        return np.zeros(nc), np.eye(nc)
    t_p, N = np.empty(nc), np.empty((nc, nc))
    r = decompose_into(np.ascontiguousarray(A), np.ascontiguousarray(Q, dtype=float), float(rtol), t_p, N)
    return t_p, N[:, :nc - r].copy()


def allocate(A, Q, t_min: float = 0.0, t_max: float = np.inf, bilateral: bool = False,
             rtol: float = RANK_RTOL) -> Allocation:
    """Tensions t with A t = Q (A: n x n_cables, Q: n); see the module docstring for the cases.

    Args:
        A: (n, n_cables), e.g. J^T.
        Q: (n,), the required generalised force.
        t_min: N, the least tension of tension-only cables (>= 0).
        t_max: N, the largest tension (> t_min; inf: none).
        bilateral: cables may push (minimum-norm tensions, no bounds).
        rtol: the rank tolerance.

    Returns:
        The :class:`Allocation`.

    Raises:
        ValueError: A and Q of shapes that do not fit.
        ModelError: bad tension bounds.
    """
    A, Q = np.asarray(A, float), np.asarray(Q, float).ravel()
    if A.ndim != 2 or Q.shape != (A.shape[0],):
        raise ValueError(f"allocate: A is {A.shape} and Q {Q.shape}; need A (n x n_cables) and Q (n,)")
    if not (np.isfinite(t_min) and t_min >= 0):
        raise ModelError(f"t_min = {t_min} N: must be finite and >= 0 (tension-only cables never push)")
    if not t_max > t_min:
        raise ModelError(f"t_max = {t_max} N must be above t_min = {t_min} N")
    nc = A.shape[1]
    t, N = np.zeros(nc), np.eye(nc)
    if nc:
        code, s, residual, held, solved = tension_solve(np.ascontiguousarray(A), np.ascontiguousarray(Q), float(t_min),
                                                        float(t_max), bool(bilateral), float(rtol), t, N)
        N = N[:, :s].copy()
    else:   # no cables: nothing to solve
        code, residual, held, solved = kernels.LEAST_SQUARES, _norm(Q), not np.any(Q), True
    best, limiting = None, []
    if not solved:
        best, limiting = best_min_tension(t, N)
    lo, hi = (float(t.min()), float(t.max())) if t.size else (0.0, 0.0)
    tol = 1e-9 * max(1.0, abs(lo), abs(hi))
    feasible = held and solved and lo >= t_min - tol and hi <= t_max + tol
    return Allocation(t, residual, METHODS[code], feasible, held, N, t_min, t_max, best, limiting)


def _bounded_qp(t_p: np.ndarray, N: np.ndarray, t_min: float, t_max: float) -> np.ndarray | None:
    """min ||t_p + N a||^2  s.t.  t_min <= t_p + N a <= t_max, in the self-stress coordinates a: the
    least-distance problem solved exactly by a compiled Lawson-Hanson active set
    (:func:`tensdrake.allocation_kernels.least_distance_tensions`; tests hold it equal to a Clarabel
    program and to scipy's NNLS). None when the bounds exclude every a."""
    t = np.empty(len(t_p))
    ok = least_distance_tensions(np.ascontiguousarray(t_p, dtype=float), np.ascontiguousarray(N, dtype=float),
                                 float(t_min), float(t_max), t)
    return t if ok else None


def max_min_tension(t_p: np.ndarray, N: np.ndarray, upper: float = np.inf, box: float | None = None,
                    top: int | None = None) -> tuple[np.ndarray, float] | None:
    """The LP max tau s.t. tau <= t = t_p + N a <= upper (and |a_i| <= box if given; either bound keeps
    a homogeneous problem bounded; ``top``: a cable held at t = upper): (t, tau) at the optimum, or
    None if the LP has no solution.

    Args:
        t_p: the minimum-norm tensions, (n_cables,), N.
        N: the self-stress basis, (n_cables, s).
        upper: N, the largest tension.
        box: a bound on each self-stress coordinate, or None.
        top: the index of a cable held at ``upper``, or None.

    Returns:
        ``(t, tau)``, or None.
    """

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

    Args:
        t_p: the minimum-norm tensions, (n_cables,), N.
        N: the self-stress basis, (n_cables, s).

    Returns:
        ``(tau, cables)``: the best minimum tension, N, and the limiting cables, 1-based.
    """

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
