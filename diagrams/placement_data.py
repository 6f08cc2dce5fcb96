"""Placement data (ch. 7.4) of a structure the nodal FEM refuses (a free platform), from the multibody model.

The Gramian criteria need, at the operating point, the mass and stiffness matrices and each candidate
cable's input column J_j = dL_j/dtheta (the FEM's Pi H S_a: a unit tension in cable j acts on the
generalised coordinates through its length Jacobian) with its sensing gain g_j = dT_j/dL_j (the FEM's
k_ax). Here all of it comes from the Drake linearisation of the plant with the model's own rest lengths
at home (tension-only cables, every tension sensed), in velocity coordinates theta (dq = N dtheta):

* M: the mass matrix, K = -M A_vq N (elastic, geometric and gravity stiffness, as
  ``tensdrake.diagrams.linearization.second_order_model``), symmetrised (its skew part, from gravity and the
  cables' follower terms, is reported);
* g_j: the series stiffness of cable and piezo stack (eq. 9.28), the same law the cables apply;
* J_j = (dT_j/dq N) / g_j: the tension outputs' rows of the linearisation divided by the gain, so J
  is Drake's, and a test checks it against finite differences of the numpy kinematics' cable lengths.
"""

from __future__ import annotations

import numpy as np

from tensdrake.model import ModelError, Tensegrity


def free_platforms(model: Tensegrity) -> list[str]:
    """Bodies of ``model`` on a free joint (the nodal FEM cannot hold them)."""
    return [j.child for j in model.joints if j.kind == "free"]


def multibody_matrices(model: Tensegrity):
    """(M, K, J, gain, q0, N, notes) of ``model`` at home held by its own rest lengths (tension-only).

    J is DOF x cables (velocity coordinates), gain (cables,) in N/m."""
    from tensdrake.cable_law import cable_parameters, series_stiffness
    from .linearization import LinearizationDiagram, second_order_model
    from .vibration_plants import model_operating_point

    op = model_operating_point(model)
    n = len(model.cables)
    body = free_platforms(model)[0] if free_platforms(model) else list(model.bodies)[-1]
    diag = LinearizationDiagram(model, op.rest_lengths, body, bilateral=False,
                                sensed_cables=list(range(1, n + 1)))
    lin = diag.linearize(op.q)
    nq = len(lin.q_names)
    residual = float(np.abs(lin.f0[nq:]).max())
    M, K, _ = second_order_model(lin)
    N = lin.A[:nq, nq:]
    skew = float(np.abs(K - K.T).max() / np.abs(K).max())
    K = 0.5 * (K + K.T)
    ks, _, la, ca = cable_parameters(model)
    gain = series_stiffness(op.rest_lengths, ks, la, ca)
    tension_rows = lin.C[6:, :nq] @ N                       # dT/dtheta, (cables, DOF)
    J = (tension_rows / gain[:, None]).T
    notes = {"operating_points": "the model's home held by its own rest lengths (multibody linearisation: "
                                 "the nodal FEM refuses a free platform)",
             "cable_law": "tension-only", "home_acceleration_residual": residual, "stiffness_skew_rel": skew,
             "slack_cables": []}
    return M, K, J, gain, op.q, N, notes


def multibody_modal_data(model: Tensegrity, zeta=0.01):
    """The one operating point (home) of ``model`` as :class:`tensdrake.placement.gramian.ModalData`, and notes."""
    from tensdrake.kinematics import Kinematics
    from tensdrake.placement.gramian import modal_data_from_matrices

    M, K, J, gain, q0, _, notes = multibody_matrices(model)
    if notes["home_acceleration_residual"] > 1e-6:
        raise ModelError(f"{model.name}: its rest lengths do not hold the home (acceleration "
                         f"{notes['home_acceleration_residual']:.3g}): no operating point for placement")
    names = [c.name for c in model.cables]
    data = modal_data_from_matrices(M, K, J, gain, names, label=f"{model.name} home", zeta=zeta,
                                    positions=Kinematics(model).node_positions(q0))
    return data, notes


def with_piezo_cables(model: Tensegrity, numbers) -> Tensegrity:
    """``model`` with its piezo stacks moved to the cables ``numbers`` (1-based), every cable keeping its
    home tension: the cables that lose a stack become spool cables, each new rest length is eq. 9.30
    (``cable_law.rest_length_for_tension``) at the home length with the cable's (new) stack.

    Needs a model whose cables all give ``prestress`` and ``rest_length`` (a prestressed home) and
    whose piezo stacks are all alike (the one stack that is moved)."""
    from dataclasses import replace

    from tensdrake.cable_law import rest_length_for_tension
    from tensdrake.kinematics import Kinematics

    n = len(model.cables)
    chosen = sorted({int(k) for k in numbers})
    if not chosen or any(not 1 <= k <= n for k in chosen):
        raise ModelError(f"{model.name}: piezo cables must be cable numbers in 1..{n} (got {list(numbers)})")
    stacks = {c.piezo for c in model.cables if c.actuation == "piezo"}
    if len(stacks) != 1:
        raise ModelError(f"{model.name}: moving the piezo stacks needs one kind of stack (found {len(stacks)})")
    stack = stacks.pop()
    missing = [c.name for c in model.cables if c.prestress is None or c.rest_length is None]
    if missing:
        raise ModelError(f"{model.name}: cables {missing} have no home tension (prestress): cannot keep it")
    L = Kinematics(model).cable_lengths(Kinematics(model).q0)
    cables = []
    for i, c in enumerate(model.cables):
        piezo = stack if i + 1 in chosen else None
        actuation = "piezo" if piezo else ("spool" if c.actuation == "piezo" else c.actuation)
        la, ca = (piezo.rest_length, 1.0 / piezo.stiffness) if piezo else (0.0, 0.0)
        L0 = float(rest_length_for_tension(c.prestress, L[i], c.specific_stiffness, la, ca))
        cables.append(replace(c, actuation=actuation, piezo=piezo, rest_length=L0))
    return replace(model, cables=tuple(cables))


def self_consistent_placement(model: Tensegrity, place, max_rounds: int = 8):
    """Place, move the piezo stacks to the choice, and place again on the moved structure (the stacks
    change the stiffness, hence the modes the criteria weigh) until the choice repeats.

    ``place(data)`` chooses on one :class:`ModalData` and returns (1-based cable numbers, record). Returns
    (rounds, status): each round's ``piezo_cables`` (where the stacks were), ``chosen`` and ``record``;
    status ``"fixed point"`` (the structure with its stacks on the choice chooses it again), ``"cycle"``
    (an earlier choice came back) or ``"not converged"`` after ``max_rounds``."""
    if max_rounds < 1:
        raise ValueError(f"max_rounds must be >= 1 (got {max_rounds})")
    stacks = sorted(k + 1 for k, c in enumerate(model.cables) if c.actuation == "piezo")
    structure, rounds, seen = model, [], set()
    for _ in range(max_rounds):
        data, _ = multibody_modal_data(structure)
        chosen, record = place(data)
        chosen = sorted(int(k) for k in chosen)
        rounds.append({"piezo_cables": stacks, "chosen": chosen, "record": record})
        if chosen == stacks:
            return rounds, "fixed point"
        if tuple(chosen) in seen:
            return rounds, "cycle"
        seen.add(tuple(stacks))
        seen.add(tuple(chosen))
        stacks, structure = chosen, with_piezo_cables(model, chosen)
    return rounds, "not converged"
