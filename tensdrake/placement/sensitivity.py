"""Balanced sensitivity of thesis ch. 6 (eqs. 6.1-6.6): which cables to actuate for large motions.

x_i (6.1) is the column of task DOF i of the response table (one entry per cable), normalised to unit
length (x_i / ||x_i||: the six DOF mix degrees and millimetres; the weights of Table 11 then say how much
each DOF matters). A cable only pulls, so a DOF is moved both ways only if the chosen cables include
responses of both signs: with x+ = |x| + x and x- = |x| - x (6.3),

    S_i = (x+ . c)(x- . c) / 4 = c^T (|x x^T| - x x^T) c / 4       (6.4)

vanishes unless c moves DOF i in both directions. S = 4 sum_i w_i S_i = c^T Q c with
Q = sum_i w_i (|x_i x_i^T| - x_i x_i^T) (6.5), maximised over ||c||_1 = n_a (6.6).
"""

from __future__ import annotations

import numpy as np

from .. import catalog
from ..model import ModelError
from .objectives import Quadratic
from .responses import TASK_DOFS, ResponseTable


def thesis_weights() -> np.ndarray:
    """Table 11: x-tilt 10, y-tilt 10, z-rot 5, x-shear 1, y-shear 1, z-extension 10.

    Returns:
        The weights, in the order of ``TASK_DOFS``.

    Raises:
        ModelError: the reference data lists the DOF in another order.
    """
    ref = catalog.reference("s3_simplex")["task_space_weights"]
    if tuple(ref["order"]) != TASK_DOFS:
        raise ModelError(f"reference weights are in the order {ref['order']}, expected {TASK_DOFS}")
    return np.array(ref["values"], dtype=float)


def _normalised(table: ResponseTable) -> np.ndarray:
    X = table.values
    norms = np.linalg.norm(X, axis=0)
    if np.any(norms == 0):
        dead = [d for d, v in zip(TASK_DOFS, norms) if v == 0]
        raise ModelError(f"response table: no cable moves {', '.join(dead)} (eq. 6.1 cannot normalise it)")
    return X / norms


def sensitivity_matrix(table: ResponseTable, weights=None) -> np.ndarray:
    """Q of eq. (6.5) from the normalised responses (6.1).

    Args:
        table: the response table (cables x task DOF).
        weights: one weight >= 0 per task DOF (None: Table 11's).

    Returns:
        Q, (n_cables, n_cables).

    Raises:
        ModelError: bad weights, or a DOF that no cable moves.
    """
    w = thesis_weights() if weights is None else np.asarray(weights, dtype=float)
    if w.shape != (len(TASK_DOFS),) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ModelError(f"weights: need {len(TASK_DOFS)} finite values >= 0 ({', '.join(TASK_DOFS)})")
    Xn = _normalised(table)
    return sum(wi * (np.abs(np.outer(x, x)) - np.outer(x, x)) for wi, x in zip(w, Xn.T))


def balanced_sensitivity(table: ResponseTable, c, weights=None) -> np.ndarray:
    """S of eq. (6.5) evaluated as the product of the rectified sums (6.3)-(6.4): a second formulation
    of c^T Q c (the tests hold them equal). ``c``: one placement or a stack (P, n_cables).

    Args:
        table: the response table (cables x task DOF).
        c: one 0/1 placement (n_cables,) or a stack (P, n_cables).
        weights: one weight >= 0 per task DOF (None: Table 11's).

    Returns:
        S per placement, (P,).
    """
    w = thesis_weights() if weights is None else np.asarray(weights, dtype=float)
    C = np.atleast_2d(np.asarray(c, dtype=float))
    Xn = _normalised(table)
    return sum(wi * (C @ (np.abs(x) + x)) * (C @ (np.abs(x) - x)) for wi, x in zip(w, Xn.T))


def sensitivity_objective(table: ResponseTable, weights=None) -> Quadratic:
    """The balanced sensitivity S(c) = c^T Q c (eq. 6.5) as an objective for the placement solvers.

    Args:
        table: the response table (cables x task DOF).
        weights: one weight >= 0 per task DOF (None: Table 11's).

    Returns:
        The :class:`~tensdrake.placement.objectives.Quadratic`, its variables named by the table's cables.
    """
    return Quadratic(sensitivity_matrix(table, weights), names=list(table.cables))
