"""Fast placements without a proof: greedy growth and best-swap local search (the exact solver's first
incumbent), and exhaustive enumeration (the test oracle).
"""

from __future__ import annotations

import functools
import itertools
import math
import time

import numpy as np

from ..model import ModelError
from .objectives import MaxMin

MAX_ENUMERATION = 50_000_000   # placements; C(96, 4) = 3.3e6 and C(24, 12) = 2.7e6 pass, C(30, 15) does not
CHUNK = 100_000


def _tiebreak(obj, C: np.ndarray) -> np.ndarray:
    """Second key for a max-min objective whose minimum is still 0: the total over the rows."""
    return obj.row_values(C).sum(axis=1) if isinstance(obj, MaxMin) else np.zeros(len(C))


def _best(obj, C: np.ndarray) -> int:
    order = np.lexsort((-_tiebreak(obj, C), -obj(C)))
    return int(order[0])


def greedy(obj, n: int) -> np.ndarray:
    """Greedy growth: add, one at a time, the element that raises the objective most (ties: the larger
    total over a max-min objective's rows).

    Args:
        obj: the objective (:class:`~tensdrake.placement.objectives.Quadratic` or :class:`~tensdrake.placement.objectives.MaxMin`), maximised.
        n: the number of elements placed.

    Returns:
        The placement, a 0/1 vector (n_vars,).
    """
    c = np.zeros(obj.n_vars)
    for _ in range(n):
        free = np.flatnonzero(c == 0)
        C = np.repeat(c[None], free.size, axis=0)
        C[np.arange(free.size), free] = 1.0
        c = C[_best(obj, C)]
    return c


def local_search(obj, n: int, start: np.ndarray | None = None) -> np.ndarray:
    """Best-improvement swaps (one element in, one out) from the greedy placement until none improves.

    Args:
        obj: the objective (:class:`~tensdrake.placement.objectives.Quadratic` or :class:`~tensdrake.placement.objectives.MaxMin`), maximised.
        n: the number of elements placed.
        start: the start placement (None: :func:`greedy`'s).

    Returns:
        The placement, a 0/1 vector (n_vars,), no single swap of which improves.
    """
    c = greedy(obj, n) if start is None else np.asarray(start, float).copy()
    v = float(obj(c)[0])
    while True:
        ins, outs = np.flatnonzero(c > 0.5), np.flatnonzero(c < 0.5)
        if ins.size == 0 or outs.size == 0:
            return c
        i, o = np.meshgrid(ins, outs, indexing="ij")
        C = np.repeat(c[None], i.size, axis=0)
        C[np.arange(i.size), i.ravel()] = 0.0
        C[np.arange(i.size), o.ravel()] = 1.0
        vals = obj(C)
        k = int(np.argmax(vals))
        if vals[k] <= v + 1e-12 * max(1.0, abs(v)):
            return c
        c, v = C[k], float(vals[k])


@functools.lru_cache(maxsize=64)
def _small_combinations(N: int, n: int) -> np.ndarray:
    C = next(_combination_chunks(N, n, math.comb(N, n)))
    C.setflags(write=False)
    return C


def combinations(N: int, n: int):
    """All placements of n out of N as 0/1 rows, in lexicographic order, in chunks of at most CHUNK
    (small sets are built once and cached, read-only).

    Args:
        N: the number of candidates.
        n: the number placed.

    Yields:
        Chunks of placements, each (k, N).
    """
    if math.comb(N, n) <= CHUNK:
        yield _small_combinations(N, n)
        return
    yield from _combination_chunks(N, n, CHUNK)


def _combination_chunks(N: int, n: int, size: int):

    it = itertools.combinations(range(N), n)
    while True:
        idx = np.array(list(itertools.islice(it, size)), dtype=np.intp).reshape(-1, n)
        if idx.size == 0:
            return
        C = np.zeros((len(idx), N))
        np.put_along_axis(C, idx, 1.0, axis=1)
        yield C


def enumerate_best(obj, n: int, rtol: float = 1e-9):
    """Exhaustive search: (best value, list of all optimal placements (1-based), elapsed s).
    Ties: values within rtol x max(1, |best|).

    Args:
        obj: the objective (:class:`~tensdrake.placement.objectives.Quadratic` or :class:`~tensdrake.placement.objectives.MaxMin`), maximised.
        n: the number of elements placed.
        rtol: the tolerance of a tie, relative to max(1, abs(best)).

    Returns:
        ``(best, ties, seconds)``: the best value, every optimal placement as a list of 1-based
        candidate numbers, and the time taken, s.

    Raises:
        ModelError: more placements than ``MAX_ENUMERATION``.
    """
    N = obj.n_vars
    count = math.comb(N, n)
    if count > MAX_ENUMERATION:
        raise ModelError(f"brute force over C({N}, {n}) = {count:.3g} placements is too many "
                         f"(limit {MAX_ENUMERATION:.0e}); use the exact solver")
    t0 = time.perf_counter()
    best, ties = -np.inf, []
    for C in combinations(N, n):
        v = obj(C)
        m = float(v.max())
        tol = rtol * max(1.0, abs(max(m, best)))
        if m > best + tol:
            best, ties = m, []
        if m >= best - tol:
            ties += [[int(j) + 1 for j in np.flatnonzero(row)] for row in C[v >= best - tol]]
            best = max(best, m)
    return best, ties, time.perf_counter() - t0
