"""Mixed-integer linear programs written as a Drake ``MathematicalProgram``, solved by either solver
the environment has without a licence:

* ``"bnb"``: Drake's ``MixedIntegerBranchAndBound`` over Clp (plain branch and bound on LP
  relaxations; it stops at an absolute or relative gap of 1e-2);
* ``"highs"``: HiGHS (through ``scipy.optimize.milp``; presolve, cutting planes, heuristics), fed the
  program's own matrices, so one formulation serves both.

Measured on the prestress cable selection (36 binaries, 22 instants, ~1200 tensions): Drake's branch
and bound had not finished after 15 minutes, HiGHS took 10 s (big-M relaxations are weak; plain
branch and bound explores most of the tree). Small instances agree (tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import TensdrakeError

SOLVERS = ("highs", "bnb")


@dataclass
class MilpResult:
    ok: bool
    x: np.ndarray | None     # values of prog.decision_variables(), in that order
    cost: float
    message: str

    def value(self, prog, variables) -> np.ndarray:
        return self.x[prog.FindDecisionVariableIndices(list(np.ravel(variables)))]


def solve(prog, solver: str = "highs", time_limit: float | None = None) -> MilpResult:
    """Solve a program with linear costs and linear / bounding-box constraints and binary variables."""
    if solver not in SOLVERS:
        raise TensdrakeError(f"MILP solver {solver!r}: use one of {', '.join(SOLVERS)}")
    return _highs(prog, time_limit) if solver == "highs" else _bnb(prog)


def _bnb(prog) -> MilpResult:
    from pydrake.solvers import ClpSolver, MixedIntegerBranchAndBound, SolutionResult

    bnb = MixedIntegerBranchAndBound(prog, ClpSolver().solver_id())
    status = bnb.Solve()
    if status != SolutionResult.kSolutionFound:
        return MilpResult(False, None, np.inf, f"branch and bound: {status}")
    x = np.array([bnb.GetSolution(v) for v in prog.decision_variables()])
    return MilpResult(True, x, float(bnb.GetOptimalCost()), "branch and bound: optimal within its gap")


def _highs(prog, time_limit: float | None) -> MilpResult:
    import scipy.sparse as sp
    from pydrake.symbolic import Variable
    from scipy.optimize import Bounds, LinearConstraint, milp

    unsupported = [b for group in (prog.quadratic_costs(), prog.generic_costs(), prog.quadratic_constraints(),
                                   prog.lorentz_cone_constraints(), prog.generic_constraints()) for b in group]
    if unsupported:
        raise ValueError("the HiGHS bridge takes linear costs and linear constraints only")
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
    constraints = [LinearConstraint(sp.vstack(blocks).tocsr(), np.concatenate(lo), np.concatenate(hi))] if blocks else []
    options = {} if time_limit is None else {"time_limit": float(time_limit)}
    res = milp(c, constraints=constraints, integrality=integer, bounds=Bounds(lb, ub), options=options)
    if res.status != 0 or res.x is None:
        return MilpResult(False, None, np.inf, f"HiGHS: {res.message}")
    x = res.x.copy()
    x[integer > 0] = np.round(x[integer > 0])
    return MilpResult(True, x, float(res.fun + offset), f"HiGHS: {res.message}")
