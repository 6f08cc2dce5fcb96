"""Natural frequencies and damping ratios: eigen-analysis of a linear state matrix, and the multibody
modes of a model (Drake ``Linearize`` of the continuous plant + cables at a static equilibrium).

The eigen-analysis itself is :func:`tensdrake.modal.modal_analysis`, shared with the FEM.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from tensdrake.modal import ZERO_RTOL, ModalResult, modal_analysis  # noqa: F401  (re-exported)

from .equilibrium import solve_equilibrium
from .plant import build_diagram

# --------------------------------------------------------------------------------------------------
# Multibody modes
# --------------------------------------------------------------------------------------------------

def linearized_state_matrix(md, q_model) -> np.ndarray:
    """A of the continuous diagram ``md`` (plant + cables) at q (model order), v = 0; Drake's state order.

    Args:
        md: a continuous :class:`tensdrake.diagrams.plant.ModelDiagram`.
        q_model: the coordinates, model order.

    Returns:
        A, (nq + nv, nq + nv).

    Raises:
        ValueError: a discrete plant.
    """
    if md.plant.time_step() != 0.0:
        raise ValueError("linearise the continuous plant (time_step 0): a discrete plant warps frequencies")
    ctx = md.diagram.CreateDefaultContext()
    pctx = md.plant.GetMyContextFromRoot(ctx)
    md.model_plant.set_positions(pctx, q_model)
    md.plant.SetVelocities(pctx, np.zeros(md.plant.num_velocities()))
    # the equilibrium was checked by the static solve (relative residual ~1e-14); Drake's absolute check
    # would trip on a light strut's spin acceleration (I_zz ~ 1e-6 kg m^2) from round-off torques
    lin = Linearize(md.diagram, ctx, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput,
                    equilibrium_check_tolerance=1e6)
    return np.array(lin.A())


def multibody_modes(model, rest_lengths=None, bilateral: bool = False, q_guess=None,
                    zero_rtol: float = ZERO_RTOL):
    """Modes of the Drake model at the static equilibrium nearest ``q_guess`` (default: the model
    configuration).

    Args:
        model: the structure.
        rest_lengths: the cables' rest lengths, m (None: the model's).
        bilateral: cables may push.
        q_guess: where the static solve starts, model order (None: the model configuration).
        zero_rtol: the zero-eigenvalue threshold (:func:`tensdrake.modal.modal_analysis`).

    Returns:
        ``(modes, equilibrium)``: the :class:`tensdrake.modal.ModalResult` and the equilibrium found.
    """
    md = build_diagram(model, time_step=0.0, bilateral=bilateral, rest_lengths=rest_lengths, visuals=False)
    eq = solve_equilibrium(model, rest_lengths=rest_lengths, q_guess=q_guess, bilateral=bilateral, diagram=md)
    A = linearized_state_matrix(md, eq.q)
    return modal_analysis(A, model.dof, zero_rtol), eq
