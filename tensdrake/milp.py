"""Mixed-integer linear programs, one front-end for both solvers the environment has without a licence:

* ``"bnb"``: Drake's ``MixedIntegerBranchAndBound`` over Clp (plain branch and bound on LP
  relaxations; it stops at an absolute or relative gap of 1e-2, fixed in its C++);
* ``"highs"``: HiGHS (through ``scipy.optimize.milp``; presolve, cutting planes, heuristics).

:class:`LinearMIP` is the problem as data (max cost . x, lo <= A x <= hi, bounds, binaries); its
:meth:`~LinearMIP.solve` runs one engine and, when that engine fails on the problem (Drake's B&B cannot
read a node LP's status at any objective scale, HiGHS reports "Solve error" with and without
presolve), the other, saying so ("/fallback"). :func:`solve` takes a Drake ``MathematicalProgram``
(linear costs and constraints, binaries) instead, with the same engines and the same fallback.

Measured on the prestress cable selection (36 binaries, 22 instants, ~1200 tensions): Drake's branch
and bound had not finished after 15 minutes, HiGHS took 10 s (big-M relaxations are weak; plain
branch and bound explores most of the tree). Small instances agree (tests).
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse as sp
from pydrake.solvers import ClpSolver, MathematicalProgram, MixedIntegerBranchAndBound, SolutionResult
from pydrake.symbolic import Variable

from .errors import TensdrakeError

SOLVERS = ("highs", "bnb")

# B&B minimises -scale x objective: at 1e4 its fixed 1e-2 absolute gap is 1e-6 on a criterion in [0, 1].
# Some node LPs end with a Clp status that Drake's B&B cannot read ("Cannot obtain the best lower bound
# for this fathomed leaf node"), depending on the scaling: the solve is then repeated at the next scale
# (measured on the tower's basis-free DEGC, n = 4: fails at 1e4, passes at 1, 1e2, 1e6).
OBJECTIVE_SCALES = (1e4, 1e3, 1e5, 1e2, 1.0)


@contextlib.contextmanager
def _quiet_stdout():
    """HiGHS's C++ prints progress lines on file descriptor 1 whatever its options say; they would break
    `tensdrake place --json`. Point fd 1 at /dev/null for the call."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


@dataclass
class LinearMIP:
    """max cost . x  s.t. lo <= A x <= hi, lb <= x <= ub, x[binary] in {0, 1}.

    Args:
        cost: (n,).
        A: the constraint matrix, sparse (m, n).
        lo: (m,), -inf for none.
        hi: (m,), inf for none.
        lb: (n,), the variables' lower bounds.
        ub: (n,), their upper bounds.
        binary: (n,) bool mask of the binary variables.
    """
    cost: np.ndarray
    A: sp.csr_matrix
    lo: np.ndarray
    hi: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    binary: np.ndarray          # bool mask

    def program(self, scale: float = OBJECTIVE_SCALES[0]):
        """The MathematicalProgram (binaries as BINARY variables, cost -scale x cost), and its variables.

        Args:
            scale: the objective's scale (Drake's B&B reads some node LPs only at some scales).

        Returns:
            ``(prog, x)``.
        """
        prog = MathematicalProgram()
        nb = int(self.binary.sum())
        x = np.empty(self.cost.size, dtype=object)
        x[self.binary] = prog.NewBinaryVariables(nb, "c")
        x[~self.binary] = prog.NewContinuousVariables(int((~self.binary).sum()), "z")
        A = self.A.toarray()
        eq = np.isclose(self.lo, self.hi)
        if eq.any():
            prog.AddLinearEqualityConstraint(A[eq], self.lo[eq], x)
        if (~eq).any():
            prog.AddLinearConstraint(A[~eq], self.lo[~eq], self.hi[~eq], x)
        cont = ~self.binary
        prog.AddBoundingBoxConstraint(self.lb[cont], self.ub[cont], x[cont])
        prog.AddLinearCost(-scale * self.cost, 0.0, x)
        return prog, x

    def solve(self, engine: str, time_limit: float | None = None):
        """(status, x, bound): status "optimal" | "infeasible" | "limit"; bound an upper bound of max cost.x
        (None when the engine gives none). When the engine fails on this MIP (Drake's B&B status error at
        every objective scale, HiGHS's "Solve error" with and without presolve), the other engine solves
        it and the status gets the suffix "/fallback" (the caller counts it).

        Args:
            engine: ``bnb`` (Drake's MixedIntegerBranchAndBound) or ``highs``.
            time_limit: s, or None.

        Returns:
            ``(status, x, bound)``.

        Raises:
            TensdrakeError: an unknown engine.
            RuntimeError: both engines failed.
        """
        if engine not in ("bnb", "highs"):
            raise TensdrakeError(f"MILP engine {engine!r}: use bnb or highs")
        first, other = (self._bnb, self._highs) if engine == "bnb" else (self._highs, self._bnb)
        out = first(time_limit)
        if out is not None:
            return out
        out = other(time_limit)
        if out is None:
            raise RuntimeError("both MIP engines (Drake MixedIntegerBranchAndBound, HiGHS) failed on this problem")
        return (out[0] + "/fallback",) + out[1:]

    def _bnb(self, time_limit):
        for scale in OBJECTIVE_SCALES:
            prog, x = self.program(scale)
            try:
                result, bnb = _branch_and_bound(prog)
            except RuntimeError:   # a node LP with a status B&B cannot read (see OBJECTIVE_SCALES)
                continue
            if result == SolutionResult.kInfeasibleConstraints:
                return "infeasible", None, None
            if result != SolutionResult.kSolutionFound:
                raise RuntimeError(f"MixedIntegerBranchAndBound: {result}")
            return "optimal", np.array([bnb.GetSolution(v) for v in x]), None
        return None

    def _highs(self, time_limit):
        res = _highs(-self.cost, self.A, self.lo, self.hi, self.lb, self.ub, self.binary.astype(int), time_limit,
                     rel_gap=1e-9, time_floor=0.01)
        if res is None:
            return None   # HiGHS "Solve error" (seen on small cut models, scipy 1.18)
        bound = -res.mip_dual_bound if getattr(res, "mip_dual_bound", None) is not None else None
        if res.status == 2:
            return "infeasible", None, None
        if res.status == 0:
            return "optimal", res.x, bound
        return "limit", res.x, bound      # the time limit

    def lp_bound(self) -> float:
        """The LP relaxation's optimum: an upper bound of the MIP's.

        Returns:
            The bound (max cost . x of the relaxation).
        """
        up, down = np.isfinite(self.hi), np.isfinite(self.lo)
        res = scipy.optimize.linprog(-self.cost, A_ub=sp.vstack([self.A[up], -self.A[down]]),
                                     b_ub=np.r_[self.hi[up], -self.lo[down]], bounds=np.c_[self.lb, self.ub],
                                     method="highs")
        return -res.fun if res.status == 0 else -np.inf


def _branch_and_bound(prog):
    """(status, solver) of Drake's branch and bound over Clp on ``prog``."""
    bnb = MixedIntegerBranchAndBound(prog, ClpSolver().solver_id())
    return bnb.Solve(), bnb


def _highs(c, A, lo, hi, lb, ub, integrality, time_limit: float | None, rel_gap: float | None,
           time_floor: float = 0.0):
    """HiGHS on min c.x (scipy's result), with presolve, then without it when it reports a solve error
    (None: both failed). ``rel_gap`` None: HiGHS's own."""
    for presolve in (True, False):
        options = {"disp": False, "presolve": presolve}
        if rel_gap is not None:
            options["mip_rel_gap"] = rel_gap
        if time_limit is not None:
            options["time_limit"] = max(float(time_limit), time_floor)
        with _quiet_stdout():
            res = scipy.optimize.milp(c, integrality=integrality, bounds=scipy.optimize.Bounds(lb, ub),
                                      constraints=[scipy.optimize.LinearConstraint(A, lo, hi)] if A is not None else [],
                                      options=options)
        if res.status in (0, 1, 2):      # optimal, time limit, infeasible
            return res
    return None


@dataclass
class MilpResult:
    """The result of :func:`solve`.

    Args:
        ok: a solution was found.
        x: the values of ``prog.decision_variables()``, in that order (None without a solution).
        cost: the optimal cost (inf without a solution).
        message: which engine and how it ended.
    """
    ok: bool
    x: np.ndarray | None     # values of prog.decision_variables(), in that order
    cost: float
    message: str

    def value(self, prog, variables) -> np.ndarray:
        """The solution's values of some of the program's variables.

        Args:
            prog: the program solved.
            variables: its decision variables (any shape).

        Returns:
            Their values, flattened.
        """
        return self.x[prog.FindDecisionVariableIndices(list(np.ravel(variables)))]


def solve(prog, solver: str = "highs", time_limit: float | None = None) -> MilpResult:
    """Solve a program with linear costs and linear / bounding-box constraints and binary variables; when
    HiGHS fails on it (not: finds it infeasible), Drake's branch and bound does.

    Args:
        prog: the MathematicalProgram.
        solver: ``highs`` or ``bnb``.
        time_limit: s (HiGHS only), or None.

    Returns:
        The :class:`MilpResult`.

    Raises:
        TensdrakeError: an unknown solver, or a program HiGHS cannot take (non-linear costs or constraints).
    """
    if solver not in SOLVERS:
        raise TensdrakeError(f"MILP solver {solver!r}: use one of {', '.join(SOLVERS)}")
    if solver == "highs":
        result = _highs_program(prog, time_limit)
        if result is not None:
            return result
        result = _bnb_program(prog)
        return MilpResult(result.ok, result.x, result.cost, result.message + " (HiGHS failed: the fallback)")
    return _bnb_program(prog)


def _bnb_program(prog) -> MilpResult:
    status, bnb = _branch_and_bound(prog)
    if status != SolutionResult.kSolutionFound:
        return MilpResult(False, None, np.inf, f"branch and bound: {status}")
    x = np.array([bnb.GetSolution(v) for v in prog.decision_variables()])
    return MilpResult(True, x, float(bnb.GetOptimalCost()), "branch and bound: optimal within its gap")


def _highs_program(prog, time_limit: float | None) -> MilpResult | None:
    unsupported = [b for group in (prog.quadratic_costs(), prog.generic_costs(), prog.quadratic_constraints(),
                                   prog.lorentz_cone_constraints(), prog.generic_constraints()) for b in group]
    if unsupported:
        raise TensdrakeError("the HiGHS bridge takes linear costs and linear constraints only")
    n = prog.num_vars()
    c = np.zeros(n)
    offset = 0.0
    for b in prog.linear_costs():
        idx = prog.FindDecisionVariableIndices(b.variables())
        np.add.at(c, idx, b.evaluator().a())
        offset += b.evaluator().b()
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    for b in prog.bounding_box_constraints():
        idx = prog.FindDecisionVariableIndices(b.variables())
        lb[idx] = np.maximum(lb[idx], b.evaluator().lower_bound())
        ub[idx] = np.minimum(ub[idx], b.evaluator().upper_bound())
    blocks, lo, hi = [], [], []
    for b in list(prog.linear_constraints()) + list(prog.linear_equality_constraints()):
        e = b.evaluator()
        A = e.get_sparse_A().tocoo()
        idx = np.asarray(prog.FindDecisionVariableIndices(b.variables()))
        blocks.append(sp.csr_matrix((A.data, (A.row, idx[A.col])), shape=(A.shape[0], n)))
        lo.append(e.lower_bound())
        hi.append(e.upper_bound())
    integer = np.array([v.get_type() in (Variable.Type.BINARY, Variable.Type.INTEGER)
                        for v in prog.decision_variables()], dtype=float)
    binary = np.array([v.get_type() == Variable.Type.BINARY for v in prog.decision_variables()])
    lb[binary], ub[binary] = np.maximum(lb[binary], 0.0), np.minimum(ub[binary], 1.0)
    A = sp.vstack(blocks).tocsr() if blocks else None
    res = _highs(c, A, np.concatenate(lo) if blocks else None, np.concatenate(hi) if blocks else None, lb, ub,
                 integer, time_limit, rel_gap=None)
    if res is None:
        return None
    if res.status != 0 or res.x is None:
        return MilpResult(False, None, np.inf, f"HiGHS: {res.message}")
    x = res.x.copy()
    x[integer > 0] = np.round(x[integer > 0])
    return MilpResult(True, x, float(res.fun + offset), f"HiGHS: {res.message}")
