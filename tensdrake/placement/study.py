"""Placement studies as the thesis presents them: the best placement for every n, with the figures a
person reads (objective, least controllable / observable mode, per-mode relative values of
Figs. 44-47 with their spread over operating points), for any solver.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..model import ModelError
from ..sweep import run_sweep
from .ga import GASettings, solve_ga
from .gramian import CRITERIA, ModalData, build_criterion, mode_energies
from .heuristic import combinations, enumerate_best
from .milp import AUTO_ENUMERATION, Placement, solve_exact
from .objectives import Quadratic

SOLVERS = ("exact", "ga", "brute")


def solve(obj, n: int, solver: str = "exact", engine: str = "auto", seed: int = 0,
          ga: GASettings = GASettings(), time_limit: float | None = None) -> Placement:
    """One placement of n elements by ``solver``: exact (proven), ga (Table 13), brute (enumeration).

    Args:
        obj: the objective, maximised.
        n: the number of elements placed.
        solver: ``exact``, ``ga`` or ``brute``.
        engine: the exact solver's engine (:func:`~tensdrake.placement.milp.solve_exact`).
        seed: the GA's seed.
        ga: the GA's settings.
        time_limit: the exact solver's limit, s (None: none).

    Returns:
        The :class:`~tensdrake.placement.milp.Placement`.

    Raises:
        ModelError: an unknown solver, or a setting the solver refuses.
    """
    if solver == "exact":
        return solve_exact(obj, n, engine=engine, time_limit=time_limit)
    if solver == "ga":
        return solve_ga(obj, n, ga, seed)
    if solver == "brute":
        value, ties, elapsed = enumerate_best(obj, n)
        c = np.zeros(obj.n_vars)
        c[np.array(ties[0]) - 1] = 1.0
        return Placement(c, value, True, value, elapsed, "brute", 0, {"ties": ties})
    raise ModelError(f"solver must be one of {SOLVERS} (got {solver!r})")


def _sizes(n, N: int) -> list[int]:
    if n == "all":
        return list(range(1, N + 1))
    ns = [n] if isinstance(n, (int, np.integer)) else list(n)
    for k in ns:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= N:
            raise ModelError(f"number of placed cables must be 'all' or integers in 1..{N} (got {k!r})")
    return [int(k) for k in ns]


def _record(p: Placement, n: int, names: list[str]) -> dict:
    return {"n": n, "cables": [names[i - 1] for i in p.cables], "cable_numbers": p.cables,
            "objective": float(p.objective), "proven_optimal": bool(p.proven),
            "gap": None if not np.isfinite(p.bound) else float(p.gap), "solve_s": float(p.solve_s),
            "solver": p.solver}


def sensitivity_study(obj: Quadratic, n="all", solver: str = "exact", **kw) -> list[dict]:
    """Best balanced sensitivity (eq. 6.6) for each n; records as :func:`vibration_study`'s without modes.

    Args:
        obj: the sensitivity objective (:func:`~tensdrake.placement.sensitivity.sensitivity_objective`).
        n: ``all``, one size or a list of sizes.
        solver: ``exact``, ``ga`` or ``brute``.
        **kw: passed to :func:`solve` (``engine``, ``seed``, ``ga``, ``time_limit``).

    Returns:
        One record per size: ``n``, ``cables``, ``cable_numbers``, ``objective``, ``proven_optimal``,
        ``gap``, ``solve_s``, ``solver`` and ``least_mode`` (None).

    Raises:
        ModelError: a size out of range.
    """
    names = obj.names or [f"C{j + 1}" for j in range(obj.n_vars)]
    out = []
    for k in _sizes(n, obj.n_vars):
        rec = _record(solve(obj, k, solver, **kw), k, names)
        rec["least_mode"] = None
        out.append(rec)
    return out


def _size_record(task) -> dict:
    """One n of a vibration study (a sweep task: picklable in and out)."""
    energies, k, criterion, multi_op, engine, solver, kw, single_norm, single_reach, single_op_norm, t_crit1 = task
    t0 = time.perf_counter()
    crit = build_criterion(energies, k, criterion, multi_op, engine=engine)
    t_crit = t_crit1 if k == 1 else time.perf_counter() - t0
    p = solve(crit.objective, k, solver, engine=engine, **kw)
    rec = _record(p, k, energies.candidates)
    rec["normalisers_s"] = t_crit       # the exact normalisers N_i(n) (solve_s is the placement itself)
    rows = crit.ratios(p.c)
    rec["objective"] = float(rows.min())          # 0 when some mode is unreachable at this size
    rec["unreachable_modes"] = [int(energies.modes[i]) + 1 for i in np.flatnonzero(~crit.reachable)]
    E = energies.values(p.c)[0]                                  # (K, m)
    # relative to the best single element: N_i(1) instead of N_i(n) (NaN where one element reaches nothing)
    with np.errstate(divide="ignore", invalid="ignore"):
        if multi_op == "text":
            single = np.where(single_reach, rows * crit.normalisers / single_norm, np.nan)
        else:
            single = np.where(single_op_norm > 0, E / single_op_norm, np.nan).mean(axis=0)
        per_op = np.where(crit.op_normalisers > 0, E / crit.op_normalisers, 0.0)
    lm = int(np.argmin(rows))
    mode = int(energies.modes[lm])
    rec["least_mode"] = {"index": mode + 1, "frequency_Hz": float(energies.frequencies_Hz[lm]),
                         "relative": float(rows[lm])}
    rec["relative_same"] = [float(v) for v in rows]
    rec["relative_single"] = [None if not np.isfinite(v) else float(v) for v in single]
    rec["per_op_mean"] = [float(v) for v in per_op.mean(axis=0)]
    rec["per_op_std"] = [float(v) for v in per_op.std(axis=0)]
    return rec


def vibration_study(ops: list[ModalData], criterion: str = "degc", n="all", solver: str = "exact",
                    basis_free: bool = True, multi_op: str = "text", modes=None, engine: str = "auto",
                    sweep: dict | None = None, **kw) -> dict:
    """DEGC / DEGO / balanced criterion (ch. 7.4) for each n over the operating points ``ops``.

    Returns {"records": [...], "modes": ..., "dropped_modes": ...}. Each record: the chosen cables
    (thesis labels and 1-based numbers), the objective (the criterion, in [0, 1]), whether it is
    proven optimal, the solve time, the least controllable/observable mode (1-based index and its
    frequency at the first operating point), and per mode (Figs. 44-47): ``relative_same`` (its
    ratio row_i / N_i(n), whose minimum is the objective), ``relative_single`` (row_i / N_i(1)), and the
    spread of the per-operating-point ratios E_ik / max E_ik (mean and standard deviation over k).

    ``sweep``: run the sizes through :func:`tensdrake.sweep.run_sweep` with these arguments (e.g.
    ``{"max_workers": 2}`` or ``{"scheduler": "tcp://host:8786"}``); default one after the other here.

    Args:
        ops: the modal models of the operating points.
        criterion: ``degc``, ``dego`` or ``debi``.
        n: ``all``, one size or a list of sizes.
        solver: ``exact``, ``ga`` or ``brute``.
        basis_free: treat clusters of repeated modes as subspaces (:mod:`tensdrake.placement.gramian`).
        multi_op: ``text`` or ``files``.
        modes: 0-based mode indices to keep (None: all).
        engine: the exact solver's engine.
        sweep: arguments of :func:`tensdrake.sweep.run_sweep`, or None.
        **kw: passed to :func:`solve` (``seed``, ``ga``, ``time_limit``).

    Returns:
        ``records``, ``modes``, ``frequencies_Hz``, ``dropped_modes``, ``criterion``, ``basis_free``,
        ``multi_op``, ``operating_points`` and ``inactive`` (slack candidates per operating point).

    Raises:
        ModelError: an unknown criterion or a size out of range.
    """
    if criterion not in CRITERIA:
        raise ModelError(f"criterion must be one of {CRITERIA} (got {criterion!r})")
    energies = mode_energies(ops, criterion, basis_free=basis_free, modes=modes)
    sizes = _sizes(n, len(energies.candidates))
    t0 = time.perf_counter()
    crit1 = build_criterion(energies, 1, criterion, multi_op, engine=engine)
    t_crit1 = time.perf_counter() - t0
    tasks = [(energies, k, criterion, multi_op, engine, solver, kw, crit1.normalisers, crit1.reachable,
              crit1.op_normalisers, t_crit1) for k in sizes]
    if sweep is None:
        out = [_size_record(t) for t in tasks]
    else:
        out = run_sweep(_size_record, tasks, **{"desc": f"{criterion} placement", **sweep})
    if ops[0].numbers:          # some cables were left out: the records speak of cable numbers
        for r in out:
            r["cable_numbers"] = [ops[0].numbers[i - 1] for i in r["cable_numbers"]]
    return {"records": out, "modes": [int(i) + 1 for i in energies.modes],
            "frequencies_Hz": [float(f) for f in energies.frequencies_Hz],
            "dropped_modes": [i + 1 for i in energies.dropped], "criterion": criterion, "basis_free": basis_free,
            "multi_op": multi_op, "operating_points": [op.label for op in ops],
            "inactive": {op.label: list(op.inactive) for op in ops if op.inactive}}


def judge_placement(ops: list[ModalData], criterion: str, cables, basis_free: bool = True, multi_op: str = "text",
                    engine: str = "auto") -> dict:
    """A given placement (1-based candidate numbers) judged by a vibration criterion: its value, the mode
    it reaches worst, and its rank among all placements of its size (1 = the best; ties share a rank),
    by enumeration when there are at most ``milp.AUTO_ENUMERATION`` of them (else ``rank`` is None).

    Args:
        ops: the modal models of the operating points.
        criterion: ``degc``, ``dego`` or ``debi``.
        cables: the placement, 1-based cable numbers.
        basis_free: treat clusters of repeated modes as subspaces.
        multi_op: ``text`` or ``files``.
        engine: the exact solver's engine for the normalisers.

    Returns:
        ``cables``, ``cable_numbers``, ``objective``, ``least_mode``, ``relative_same``, ``rank`` and
        ``placements`` (how many of its size there are).

    Raises:
        ModelError: a cable that is no candidate, or numbers that are not distinct and in range.
    """

    energies = mode_energies(ops, criterion, basis_free=basis_free)
    N = len(energies.candidates)
    numbers = list(ops[0].numbers)
    if numbers:                 # cable numbers -> candidate numbers (some cables were left out)
        left = [int(k) for k in cables if int(k) not in numbers]
        if left:
            raise ModelError(f"placement to judge: cable(s) {left} are not candidates (no motion lengthens them)")
        cables = [numbers.index(int(k)) + 1 for k in cables]
    chosen = sorted({int(k) for k in cables})
    if len(chosen) != len(list(cables)) or not chosen or chosen[0] < 1 or chosen[-1] > N:
        raise ModelError(f"placement to judge: distinct candidate numbers in 1..{N} (got {list(cables)})")
    n = len(chosen)
    crit = build_criterion(energies, n, criterion, multi_op, engine=engine)
    c = np.zeros(N)
    c[np.array(chosen) - 1] = 1.0
    rows = crit.ratios(c)
    value = float(rows.min())
    lm = int(np.argmin(rows))
    out = {"cables": [energies.candidates[k - 1] for k in chosen],
           "cable_numbers": [numbers[k - 1] for k in chosen] if numbers else chosen, "objective": value,
           "least_mode": {"index": int(energies.modes[lm]) + 1, "frequency_Hz": float(energies.frequencies_Hz[lm]),
                          "relative": float(rows[lm])},
           "relative_same": [float(v) for v in rows], "rank": None, "placements": math.comb(N, n)}
    if math.comb(N, n) <= AUTO_ENUMERATION:
        tol = 1e-12 * max(1.0, abs(value))
        out["rank"] = 1 + int(sum(int(np.sum(crit.objective(C) > value + tol)) for C in combinations(N, n)))
    return out
