"""The balanced criterion of eqs. (7.32)-(7.35) on the exact Gramians, by enumeration.

The thesis computes the optimum of (7.35) on the almost-balanced (diagonal-Gramian) model because the
exact one is expensive (ch. 7.4.3); :mod:`.gramian`'s ``"debi"`` is that. This module evaluates the
criterion as defined: for a collocated placement p the Gramians of (A, B_p, C_p) are linear in p,

    W_c(p) = sum_j p_j W_c^(j),   W_o(p) = sum_j p_j W_o^(j),

with W^(j) the Lyapunov solutions of cable j alone (B B^T and C^T C are sums over the placed cables),
so each placement costs one eigenvalue problem: sigma = sqrt(eig(W_c W_o)) (7.33), sorted
descending. The criterion is min_i sum_k sigma_ki(p) / max_p' sum_k sigma_ki(p') over the Hankel
singular values i whose best value is not zero (a state no placement of this size reaches). The
maximum over p' is taken over every placement: this is enumeration, for small structures.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from ..model import ModelError
from .gramian import ModalData
from .heuristic import MAX_ENUMERATION, combinations

ZERO_RTOL = 1e-10


def modal_matrices(op: ModalData):
    """A, and the input columns B_j and output rows C_j of each candidate (eqs. 7.19-7.21).

    Args:
        op: the modal model of one operating point.

    Returns:
        ``(A, B, C)``: A (2m, 2m) with modal damping ``op.zeta`` (0.01 when absent), B (2m, n) with
        column j the candidate's input, C (n, 2m) with row j its (collocated) output.
    """
    m = op.n_modes
    Om = np.diag(op.omega)
    zeta = np.full(m, 0.01) if op.zeta is None else op.zeta
    A = np.block([[np.zeros((m, m)), Om], [-Om, -np.diag(2 * zeta * op.omega)]])
    B = np.vstack([np.zeros((m, op.b.shape[1])), op.b])                       # (2m, n)
    C = np.hstack([(op.gain[:, None] * op.b.T) / op.omega[None, :], np.zeros((op.b.shape[1], m))])  # (n, 2m)
    return A, B, C


def cable_gramians(op: ModalData) -> tuple[np.ndarray, np.ndarray]:
    """The Gramians of every candidate alone.

    Args:
        op: the modal model of one operating point.

    Returns:
        ``(W_c, W_o)``, each (n, 2m, 2m): entry j the Lyapunov solutions of candidate j alone.
    """
    A, B, C = modal_matrices(op)
    Wc = np.array([scipy.linalg.solve_continuous_lyapunov(A, -np.outer(B[:, j], B[:, j])) for j in range(B.shape[1])])
    Wo = np.array([scipy.linalg.solve_continuous_lyapunov(A.T, -np.outer(C[j], C[j])) for j in range(C.shape[0])])
    return Wc, Wo


def hankel_values(gramians, C: np.ndarray) -> np.ndarray:
    """The Hankel singular values of each collocated placement.

    Args:
        gramians: ``(W_c, W_o)`` of every candidate (:func:`cable_gramians`).
        C: placements, (P, n).

    Returns:
        The Hankel singular values, descending, (P, 2m).
    """
    Wc_j, Wo_j = gramians
    Wc = np.einsum("pj,jab->pab", C, Wc_j)
    Wo = np.einsum("pj,jab->pab", C, Wo_j)
    ev = np.linalg.eigvals(Wc @ Wo).real
    return np.sqrt(np.clip(-np.sort(-ev, axis=1), 0.0, None))


def best_hankel_placement(ops: list[ModalData], n: int) -> dict:
    """Enumerate every collocated placement of n cables: the optimum of (7.35) on the exact Gramians,
    and the per-HSV normalisers.

    Args:
        ops: the modal models of the operating points (same candidates).
        n: the number of cables placed.

    Returns:
        ``cables`` (the best placement's candidate names), ``objective`` (its criterion), ``normalisers``
        (each HSV's best sum), ``reached`` (how many HSVs some placement reaches), ``criterion`` (every
        placement's) and ``placements`` (the 0/1 rows, in that order).

    Raises:
        ModelError: more placements than the enumeration limit.
    """
    N = ops[0].b.shape[1]
    if math.comb(N, n) > MAX_ENUMERATION:
        raise ModelError(f"the exact-Gramian criterion enumerates C({N}, {n}) placements: too many")
    grams = [cable_gramians(op) for op in ops]
    sums, placements = [], []
    for C in combinations(N, n):
        sums.append(sum(hankel_values(g, C) for g in grams))
        placements.append(C)
    S = np.vstack(sums)
    Cs = np.vstack(placements)
    norm = S.max(axis=0)
    reached = norm > ZERO_RTOL * norm.max()
    crit = (S[:, reached] / norm[reached]).min(axis=1)
    k = int(np.argmax(crit))
    return {"cables": [ops[0].candidates[j] for j in np.flatnonzero(Cs[k])], "objective": float(crit[k]),
            "normalisers": norm, "reached": int(reached.sum()), "criterion": crit, "placements": Cs}
