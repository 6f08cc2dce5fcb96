"""Exact placement: mixed-integer linear programs on Drake's MathematicalProgram, with a proof of optimality.

Formulations (one each, built as a :class:`LinearMIP` and handed to an engine):

* max c^T Q c, ||c||_1 = n (ch. 6): McCormick products y_ij = c_i c_j (i < j) with
  y_ij <= c_i, y_ij <= c_j, y_ij >= c_i + c_j - 1, y_ij >= 0, and the RLT equalities
  sum_{j != i} y_ij = (n - 1) c_i (the cardinality row multiplied by c_i), which make the LP
  relaxation tight enough that the trees stay small.
* max_c min_r row_r(c) (ch. 7.4): the epigraph max tau, tau <= L_r . c + sum_p W_rp t_p, with each
  concave piece t_p bounded by its cuts t_p <= w . c (``objectives.py``).

Each MIP goes to the one MILP front-end, :class:`tensdrake.milp.LinearMIP` (Drake's B&B, retried at
other objective scales when it cannot read a node LP's status; HiGHS, retried without presolve; the
other engine when one fails): each such switch is counted in ``Placement.info["fallbacks"]``.

The proof. Drake's ``MixedIntegerBranchAndBound`` stops at a 1 % gap (absolute 1e-2, relative 1e-2,
fixed in its C++ and not settable from Python), and accepts binaries within 1e-5 of 0/1. So the solve
is a loop around it: start from a local-search incumbent v (``heuristic.py``), ask the MILP for a
placement with objective >= v + tol; each answer is rounded and evaluated exactly; a better one
becomes the incumbent, a worse one (round-off, or an outer approximation that was too optimistic) is
excluded by a no-good cut and gives its cuts to the pieces. When the MILP is infeasible, no placement
beats v by more than ``tol``: that infeasibility is the proof (``proven=True``, ``gap <= tol``).

Engines: ``"bnb"``: ``MixedIntegerBranchAndBound`` over Clp, as docs/design.md says; ``"highs"``: the same
MIP data through scipy's HiGHS (``scipy.optimize.milp``, with presolve and cuts); ``"enumerate"``: every
placement (exhaustive, also a proof); ``"auto"`` (default): enumeration up to ``AUTO_ENUMERATION``
placements (milliseconds for the 15-cable tower), Drake's B&B up to ``AUTO_BNB_MAX_VARS`` candidates,
HiGHS beyond. A ``time_limit`` stops the loop; the result then says ``proven=False`` and gives the best
bound known (the LP relaxation's, or HiGHS's). HiGHS honours the limit inside a solve; a single Drake B&B
run cannot be interrupted, so with ``"bnb"`` the limit is checked between its runs.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..milp import LinearMIP
from ..model import ModelError
from .heuristic import enumerate_best, local_search
from .objectives import MaxMin, Quadratic

ENGINES = ("auto", "bnb", "highs", "enumerate")
AUTO_ENUMERATION = 200_000   # "auto" enumerates up to this many placements (C(15, 7) = 6435, C(96, 3) = 142880)
AUTO_BNB_MAX_VARS = 40       # "auto" uses Drake's B&B up to this many candidates, HiGHS beyond (measured on
                             # tower-6, 96 cables, basis-free DEGC n = 3: one B&B run took 530 s, and it
                             # cannot be interrupted; HiGHS reached a tighter bound within its 60 s limit)
TOL = 1e-6          # optimality tolerance, relative to max(1, |objective|)


@dataclass
class Placement:
    """One solved placement. ``cables`` are 1-based positions in the candidate list.

    Args:
        c: the placement, a 0/1 vector over the candidates.
        objective: its objective value.
        proven: whether it is proven optimal (to the solver's tolerance).
        bound: an upper bound on the optimum (at most objective + tol when proven).
        solve_s: the solve's wall time, s.
        solver: which solver found it (``exact/<engine>``, ``ga``, ...).
        iterations: the solver's iterations (MILP rounds, GA generations).
        info: the solver's details (ties, excluded placements, cuts, fallbacks, ...).
    """
    c: np.ndarray
    objective: float
    proven: bool
    bound: float                 # an upper bound on the optimum (== objective + tol at most when proven)
    solve_s: float
    solver: str
    iterations: int = 0
    info: dict = field(default_factory=dict)

    @property
    def cables(self) -> list[int]:
        """The placed candidates, 1-based positions in the candidate list."""
        return [int(i) + 1 for i in np.flatnonzero(self.c > 0.5)]

    @property
    def gap(self) -> float:
        """bound - objective (>= 0): how far the optimum may lie above this placement."""
        return max(0.0, self.bound - self.objective)


# --------------------------------------------------------------------------------------------------
# The MIP data and the engines
# --------------------------------------------------------------------------------------------------

# --------------------------------------------------------------------------------------------------
# Formulations
# --------------------------------------------------------------------------------------------------

def _no_goods(excluded: list[np.ndarray], n_x: int, n_c: int):
    """sum_{j in S} c_j <= n - 1 for each excluded placement S (rows over all variables)."""
    rows = []
    for c in excluded:
        r = np.zeros(n_x)
        r[:n_c] = c
        rows.append(r)
    return rows, [c.sum() - 1 for c in excluded]


def quadratic_mip(obj: Quadratic, n: int, cutoff: float, excluded: list[np.ndarray]) -> LinearMIP:
    """McCormick + RLT MILP for max c^T Q c, ||c||_1 = n, objective >= cutoff.

    Args:
        obj: the quadratic objective.
        n: the number of elements placed.
        cutoff: the least objective asked for.
        excluded: placements excluded by no-good cuts.

    Returns:
        The MILP (variables: c, then the products y_ij for i < j).
    """
    N = obj.n_vars
    Q = obj.Q
    pairs = list(itertools.combinations(range(N), 2))
    nx = N + len(pairs)
    cost = np.r_[np.diag(Q), [2.0 * Q[i, j] for i, j in pairs]]
    rows, lo, hi = [], [], []

    def add(entries, l, h):
        r = np.zeros(nx)
        for k, v in entries:
            r[k] += v
        rows.append(r)
        lo.append(l)
        hi.append(h)

    add([(i, 1.0) for i in range(N)], n, n)
    for p, (i, j) in enumerate(pairs):
        y = N + p
        add([(y, 1.0), (i, -1.0)], -np.inf, 0.0)
        add([(y, 1.0), (j, -1.0)], -np.inf, 0.0)
        add([(y, 1.0), (i, -1.0), (j, -1.0)], -1.0, np.inf)
    for i in range(N):   # RLT: c_i * (sum_j c_j - n) = 0
        entries = [(N + p, 1.0) for p, (a, b) in enumerate(pairs) if i in (a, b)]
        add(entries + [(i, -(n - 1.0))], 0.0, 0.0)
    rows.append(cost.copy())
    lo.append(cutoff)
    hi.append(np.inf)
    ng, ng_hi = _no_goods(excluded, nx, N)
    rows += ng
    lo += [-np.inf] * len(ng)
    hi += ng_hi
    binary = np.r_[np.ones(N, bool), np.zeros(len(pairs), bool)]
    return LinearMIP(cost, sp.csr_matrix(np.array(rows)), np.array(lo, float), np.array(hi, float),
                     np.zeros(nx), np.ones(nx), binary)


def maxmin_mip(obj: MaxMin, n: int, cutoff: float, excluded: list[np.ndarray], cuts: list[list[np.ndarray]]) -> LinearMIP:
    """Epigraph MILP: max tau s.t. tau <= L_r c + W_r t, t_p <= cuts_p . c, ||c||_1 = n, tau >= cutoff.

    Args:
        obj: the max-min objective.
        n: the number of elements placed.
        cutoff: the least objective asked for.
        excluded: placements excluded by no-good cuts.
        cuts: per piece, the coefficient vectors of its cuts.

    Returns:
        The MILP (variables: c, then one t_p per piece, then tau).
    """
    N = obj.n_vars
    P = len(obj.pieces)
    R = obj.linear.shape[0]
    nx = N + P + 1
    tau = N + P
    blocks, lo, hi = [], [], []
    card = np.zeros((1, nx))
    card[0, :N] = 1
    blocks.append(card)
    lo.append([n])
    hi.append([n])
    epi = np.zeros((R, nx))
    epi[:, :N] = -obj.linear
    epi[:, N:N + P] = -obj.weights
    epi[:, tau] = 1.0
    blocks.append(epi)
    lo.append(-np.inf * np.ones(R))
    hi.append(np.zeros(R))
    for p, ws in enumerate(cuts):
        if not ws:
            continue
        M = np.zeros((len(ws), nx))
        M[:, :N] = -np.array(ws)
        M[:, N + p] = 1.0
        blocks.append(M)
        lo.append(-np.inf * np.ones(len(ws)))
        hi.append(np.zeros(len(ws)))
    ng, ng_hi = _no_goods(excluded, nx, N)
    if ng:
        blocks.append(np.array(ng))
        lo.append(-np.inf * np.ones(len(ng)))
        hi.append(np.array(ng_hi, float))
    cost = np.zeros(nx)
    cost[tau] = 1.0
    ub_t = obj.upper_bounds() if P else np.zeros(0)
    # tau is at most the largest row at the full placement
    tau_hi = float(obj.row_values(np.ones(N)).min()) if R else 0.0
    lb = np.r_[np.zeros(N + P), cutoff]
    ub = np.r_[np.ones(N), ub_t, max(tau_hi, cutoff) + 1.0]
    binary = np.r_[np.ones(N, bool), np.zeros(P + 1, bool)]
    return LinearMIP(cost, sp.csr_matrix(np.vstack(blocks)), np.concatenate(lo), np.concatenate(hi), lb, ub, binary)


# --------------------------------------------------------------------------------------------------
# The proof loop
# --------------------------------------------------------------------------------------------------

def _check_n(n: int, N: int):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= N:
        raise ModelError(f"number of placed elements must be an integer in 1..{N} (got {n!r})")


def solve_exact(obj, n: int, engine: str = "auto", tol: float = TOL, time_limit: float | None = None,
                incumbent: np.ndarray | None = None, max_iterations: int = 10_000) -> Placement:
    """The best placement of ``n`` elements for a :class:`Quadratic` or :class:`MaxMin` objective,
    proven optimal to ``tol`` x max(1, |objective|) (module docstring).

    Args:
        obj: the objective (:class:`~tensdrake.placement.objectives.Quadratic` or
            :class:`~tensdrake.placement.objectives.MaxMin`), maximised.
        n: the number of elements placed, 1..n_vars.
        engine: ``auto``, ``bnb``, ``highs`` or ``enumerate`` (module docstring).
        tol: the optimality tolerance, relative to max(1, abs(objective)).
        time_limit: s of wall time (None: none); when reached the result is not proven.
        incumbent: a start placement (None: the local search's).
        max_iterations: the most MILP rounds.

    Returns:
        The :class:`Placement`.

    Raises:
        ModelError: n or the engine out of range.
        RuntimeError: the MILP returned a placement of another size (a solver fault).
    """

    N = obj.n_vars
    _check_n(n, N)
    if engine not in ENGINES:
        raise ModelError(f"engine must be one of {ENGINES} (got {engine!r})")
    t0 = time.perf_counter()
    if engine == "auto":
        engine = ("enumerate" if math.comb(N, n) <= AUTO_ENUMERATION else "bnb" if N <= AUTO_BNB_MAX_VARS
                  else "highs")
    if engine == "enumerate":
        value, ties, _ = enumerate_best(obj, n)
        c = np.zeros(N)
        c[np.array(ties[0]) - 1] = 1.0
        return Placement(c, value, True, value, time.perf_counter() - t0, "exact/enumerate", 0,
                         {"ties": ties})
    c_best = local_search(obj, n) if incumbent is None else np.asarray(incumbent, float)
    v_best = float(obj(c_best)[0])
    if n == N:   # one placement
        return Placement(c_best, v_best, True, v_best, time.perf_counter() - t0, f"exact/{engine}", 0)
    excluded: list[np.ndarray] = []
    is_maxmin = isinstance(obj, MaxMin)
    cuts = [list(p.initial_cuts()) + [p.cut(c_best)] for p in obj.pieces] if is_maxmin else []
    bound = None
    fallbacks = 0
    for it in range(1, max_iterations + 1):
        delta = tol * max(1.0, abs(v_best))
        remaining = None if time_limit is None else time_limit - (time.perf_counter() - t0)
        if remaining is not None and remaining <= 0:
            break
        mip = (maxmin_mip(obj, n, v_best + delta, excluded, cuts) if is_maxmin
               else quadratic_mip(obj, n, v_best + delta, excluded))
        status, x, b = mip.solve(engine, remaining)
        if status.endswith("/fallback"):
            fallbacks += 1
            status = status.split("/")[0]
        if status == "infeasible":
            return Placement(c_best, v_best, True, v_best + delta, time.perf_counter() - t0, f"exact/{engine}", it,
                             {"excluded": len(excluded), "cuts": sum(map(len, cuts)), "fallbacks": fallbacks})
        if status == "limit":
            bound = b
            if x is None:
                break
        c = (x[:N] > 0.5).astype(float)
        if c.sum() != n:
            raise RuntimeError(f"MIP returned a placement of {int(c.sum())} elements, not {n}")
        v = float(obj(c)[0])
        if v > v_best:
            c_best, v_best = c, v
        if v < v_best + delta:
            excluded.append(c)
        if is_maxmin:
            for p, piece in enumerate(obj.pieces):
                cuts[p].append(piece.cut(c))
        if status == "limit":
            break
    if bound is None:
        mip = (maxmin_mip(obj, n, -np.inf, [], cuts) if is_maxmin else quadratic_mip(obj, n, -np.inf, []))
        bound = mip.lp_bound()
    return Placement(c_best, v_best, False, max(bound, v_best), time.perf_counter() - t0, f"exact/{engine}",
                     it, {"excluded": len(excluded), "stopped": "time limit", "fallbacks": fallbacks})
