"""The genetic algorithm the thesis used (Table 13), as the baseline the exact solver is compared with.

Table 13: crossover fraction 0.8, population 200, 5 stall generations, function tolerance 1e-6
(MATLAB ``ga``; the settings it leaves at MATLAB's defaults are MATLAB's: elite count 5 % of the
population, at most 100 x n_vars generations, stochastic-uniform selection on rank-scaled fitness).
Individuals are placements of exactly n elements: crossover keeps the elements both parents share
and fills up at random from the others; mutation swaps one placed element for an unplaced one.
It stops when the best objective improved by less than the tolerance (relative, as MATLAB's average
relative change) over the stall generations. Seeded: the same seed gives the same result.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..model import ModelError
from .milp import Placement

TABLE_13 = {"population": 200, "crossover_fraction": 0.8, "max_stall_generations": 5, "function_tolerance": 1e-6}


@dataclass(frozen=True)
class GASettings:
    """The GA's settings (Table 13, MATLAB's defaults for the rest).

    Args:
        population: individuals per generation (>= 2).
        crossover_fraction: the share of the non-elite children made by crossover (0..1).
        max_stall_generations: generations without improvement before it stops (>= 1).
        function_tolerance: the relative improvement over the stall generations that counts as none.
        elite_fraction: the share of the population kept as it is.
        max_generations: the most generations (None: 100 x the number of candidates).

    Raises:
        ModelError: a setting out of range.
    """
    population: int = TABLE_13["population"]
    crossover_fraction: float = TABLE_13["crossover_fraction"]
    max_stall_generations: int = TABLE_13["max_stall_generations"]
    function_tolerance: float = TABLE_13["function_tolerance"]
    elite_fraction: float = 0.05
    max_generations: int | None = None      # MATLAB default 100 x n_vars

    def __post_init__(self):
        if self.population < 2 or not 0 <= self.crossover_fraction <= 1 or self.max_stall_generations < 1:
            raise ModelError(f"GA settings out of range: {self}")


def _random_placements(rng, P: int, N: int, n: int) -> np.ndarray:
    keys = rng.random((P, N))
    idx = np.argpartition(keys, n - 1, axis=1)[:, :n] if n < N else np.tile(np.arange(N), (P, 1))
    C = np.zeros((P, N))
    np.put_along_axis(C, idx, 1.0, axis=1)
    return C


def _sus(rng, weights: np.ndarray, k: int) -> np.ndarray:
    """Stochastic universal sampling: k parents, spaced evenly on the cumulative weights."""
    cum = np.cumsum(weights / weights.sum())
    pointers = (rng.random() + np.arange(k)) / k
    return np.minimum(np.searchsorted(cum, pointers), len(weights) - 1)


def solve_ga(obj, n: int, settings: GASettings = GASettings(), seed: int = 0) -> Placement:
    """Best placement of ``n`` elements found by the GA (``proven=False``; ``bound`` = +inf).

    Args:
        obj: the objective (a :class:`~tensdrake.placement.objectives.Quadratic` or
            :class:`~tensdrake.placement.objectives.MaxMin`), maximised.
        n: the number of elements placed, 1..n_vars.
        settings: the GA's settings.
        seed: the random seed (the same seed gives the same result).

    Returns:
        The :class:`~tensdrake.placement.milp.Placement` (``info``: generations, evaluations, seed).

    Raises:
        ModelError: n out of range.
    """
    N = obj.n_vars
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= N:
        raise ModelError(f"number of placed elements must be an integer in 1..{N} (got {n!r})")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    P = settings.population
    n_elite = max(1, math.ceil(settings.elite_fraction * P))
    max_gen = settings.max_generations or 100 * N
    pop = _random_placements(rng, P, N, n)
    fit = obj(pop)
    history = [float(fit.max())]
    gen = 0
    evaluations = P
    for gen in range(1, max_gen + 1):
        order = np.argsort(-fit)
        elite = pop[order[:n_elite]]
        rank_w = 1.0 / np.sqrt(np.arange(1, P + 1))          # MATLAB's rank scaling
        w = np.empty(P)
        w[order] = rank_w
        n_child = P - n_elite
        n_cross = int(round(settings.crossover_fraction * n_child))
        parents = pop[_sus(rng, w, 2 * n_cross + (n_child - n_cross))]
        p1, p2 = parents[:n_cross], parents[n_cross:2 * n_cross]
        common = p1 * p2
        other = np.clip(p1 + p2 - 2 * common, 0, 1)
        need = n - common.sum(axis=1)
        keys = rng.random(other.shape) + (1 - other) * 2.0      # unshared elements of either parent first
        children = common.copy()
        for r in range(n_cross):
            if need[r] > 0:
                children[r, np.argsort(keys[r])[:int(need[r])]] = 1.0
        mutants = parents[2 * n_cross:].copy()
        for r in range(len(mutants)):
            ins, outs = np.flatnonzero(mutants[r] > 0.5), np.flatnonzero(mutants[r] < 0.5)
            if ins.size and outs.size:
                mutants[r, rng.choice(ins)] = 0.0
                mutants[r, rng.choice(outs)] = 1.0
        new = np.vstack([children, mutants])
        pop = np.vstack([elite, new])
        fit = np.r_[fit[order[:n_elite]], obj(new)]
        evaluations += len(new)
        history.append(float(fit.max()))
        if len(history) > settings.max_stall_generations:
            old = history[-1 - settings.max_stall_generations]
            change = (history[-1] - old) / max(abs(history[-1]), 1e-300)
            if change <= settings.function_tolerance:
                break
    k = int(np.argmax(fit))
    return Placement(pop[k].copy(), float(fit[k]), False, float("inf"), time.perf_counter() - t0, "ga", gen,
                     {"generations": gen, "evaluations": evaluations, "seed": seed})
