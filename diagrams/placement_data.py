"""Placement data (ch. 7.4) of a structure the nodal FEM refuses (a free platform), from the multibody model.

The Gramian criteria need, at each operating point, the mass and stiffness matrices and each candidate
cable's input column J_j = dL_j/dtheta (the FEM's Pi H S_a: a unit tension in cable j acts on the
generalised coordinates through its length Jacobian) with its sensing gain g_j = dT_j/dL_j (the FEM's
k_ax). Here all of it comes from the Drake linearisation of the plant held at rest at the operating
point (every tension sensed), in velocity coordinates theta (dq = N dtheta):

* M: the mass matrix, K = -M A_vq N (elastic, geometric and gravity stiffness, as
  ``tensdrake.diagrams.linearization.second_order_model``), symmetrised (its skew part, from gravity and the
  cables' follower terms, is reported);
* g_j: the series stiffness of cable and piezo stack (eq. 9.28), the same law the cables apply;
* J_j = (dT_j/dq N) / g_j: the tension outputs' rows of the linearisation divided by the gain, so J
  is Drake's, and a test checks it against finite differences of the numpy kinematics' cable lengths.

The operating points (:func:`multibody_placement_data`): a structure with rest lengths in its data (a
prestressed design such as manipulator-prestressed) at its home, tension-only, held by those rest
lengths; one without them (the thesis's manipulator, whose rest lengths are commanded) at poses of the
ch. 8 motion held at rest by inverse statics, as ``tensdrake tune --hold statics`` linearises them:
tension-only where that holds the pose, else with ``bilateral`` cables (the thesis's model, whose mid
and outer cables push).
"""

from __future__ import annotations

import numpy as np

from tensdrake.cable_law import cable_parameters, series_stiffness
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.placement.gramian import modal_data_from_matrices
from tensdrake.statics import null_space, rest_lengths_for_pose
from tensdrake.transforms import with_piezo_cables

from .linearization import LinearizationDiagram, second_order_model
from .trajectory_loads import reference_motion
from .vibration_plants import OperatingPoint, model_operating_point

# The largest generalised acceleration at rest (m/s^2 or rad/s^2) of an operating point: a settled structure
# (`tensdrake settle`, relative force residual 1e-9) is at ~2e-9; a hand-written one at 1e-4 .. 10.
EQUILIBRIUM_TOLERANCE = 1e-6
THESIS_OPERATING_POINTS = 5     # t0 + (0, T/4, T/2, 3T/4, T): the thesis's operating times (Table 16)


def free_platforms(model: Tensegrity) -> list[str]:
    """Bodies of ``model`` on a free joint (the nodal FEM cannot hold them).

    Args:
        model: the structure.

    Returns:
        Their names.
    """
    return [j.child for j in model.joints if j.kind == "free"]


def multibody_matrices(model: Tensegrity, op=None, bilateral: bool = False):
    """(M, K, J, gain, q0, N, notes) of ``model`` held at rest at the operating point ``op``
    (:class:`tensdrake.diagrams.vibration_plants.OperatingPoint`; default its home held by its own rest
    lengths), cables tension-only or ``bilateral``.

    J is DOF x cables (velocity coordinates), gain (cables,) in N/m.

    Args:
        model: the structure.
        op: the operating point, or None (its home).
        bilateral: cables may push.

    Returns:
        ``(M, K, J, gain, q0, N, notes)``: mass and stiffness matrices and the force Jacobian in velocity
        coordinates (directions that move no node left out), the sensing gains (N/m), the pose, dq/dv
        and notes (including ``home_acceleration_residual``).
    """

    op = model_operating_point(model) if op is None else op
    n = len(model.cables)
    body = free_platforms(model)[0] if free_platforms(model) else list(model.bodies)[-1]
    diag = LinearizationDiagram(model, op.rest_lengths, body, bilateral=bilateral,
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
    # directions that move no node (a ball-jointed strut spinning about its own axis) have neither
    # stiffness nor a cable to act on them: placement works on the M-orthogonal complement
    P = _moving_directions(model, op.q, N, M)
    if P is not None:
        M, K, J, N = P.T @ M @ P, P.T @ K @ P, P.T @ J, N @ P
    held = ("the model's home held by its own rest lengths" if op.time_s is None
            else f"the pose at t = {op.time_s:g} s of the ch. 8 motion at rest, held by inverse-statics rest lengths")
    notes = {"operating_points": f"{held} (multibody linearisation: the nodal FEM refuses a free platform)",
             "cable_law": "bilateral" if bilateral else "tension-only", "home_acceleration_residual": residual,
             "stiffness_skew_rel": skew, "slack_cables": []}
    return M, K, J, gain, np.asarray(op.q, float), N, notes


def _moving_directions(model: Tensegrity, q, N, M):
    """A basis P (velocity coordinates) of the directions that move nodes, M-orthogonal to those that move
    none; None when every direction moves a node."""
    Z = null_space(Kinematics(model).node_jacobian(np.asarray(q, float)) @ N)
    if Z.shape[1] == 0:
        return None
    return null_space(Z.T @ M)


def multibody_modal_data(model: Tensegrity, zeta=0.01, op=None, bilateral: bool = False):
    """One operating point ``op`` of ``model`` (default its home, see :func:`multibody_matrices`) as
    :class:`tensdrake.placement.gramian.ModalData`, and notes.

    Args:
        model: the structure.
        zeta: the modal damping ratio(s).
        op: the operating point, or None (its home).
        bilateral: cables may push.

    Returns:
        ``(data, notes)``.

    Raises:
        ModelError: its rest lengths do not hold the pose (an acceleration at rest above
            ``EQUILIBRIUM_TOLERANCE``).
    """

    M, K, J, gain, q0, _, notes = multibody_matrices(model, op, bilateral)
    where = "its home" if op is None or op.time_s is None else f"the pose at t = {op.time_s:g} s"
    if notes["home_acceleration_residual"] > EQUILIBRIUM_TOLERANCE:
        raise ModelError(f"{model.name}: its rest lengths do not hold {where}: at rest its largest generalised "
                         f"acceleration is {notes['home_acceleration_residual']:.3g} (m/s^2 or rad/s^2), above the "
                         f"{EQUILIBRIUM_TOLERANCE:g} an operating point needs (placement linearises at an equilibrium); "
                         f"settle it first: `tensdrake settle STRUCTURE --out settled.yaml`, then place settled.yaml")
    names = [c.name for c in model.cables]
    label = f"{model.name} home" if op is None or op.time_s is None else f"t = {op.time_s:g} s"
    data = modal_data_from_matrices(M, K, J, gain, names, label=label, zeta=zeta,
                                    positions=Kinematics(model).node_positions(q0))
    return data, notes


def motion_operating_points(model: Tensegrity, count: int, bilateral: bool):
    """``count`` evenly spaced instants of the ch. 8 motion over [t0, t_end] (5: the thesis's operating
    times of Table 16), each pose at rest held by inverse statics (tension-only, or ``bilateral``).
    A pose tension-only cables cannot hold raises :class:`ModelError` naming the cables that would push.

    Args:
        model: the structure.
        count: the number of instants (>= 1).
        bilateral: cables may push.

    Returns:
        One :class:`tensdrake.diagrams.vibration_plants.OperatingPoint` per instant.

    Raises:
        ModelError: a bad count, or a pose the cables cannot hold.
    """

    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ModelError(f"operating points: need a positive number of them (got {count!r})")
    motion = reference_motion(model)
    tr = motion.trajectory
    end = tr.t_end if tr.t_end is not None else tr.t0 + tr.period
    out = []
    for t in np.linspace(tr.t0, end, int(count)):
        q = motion.state(float(t)).q
        try:
            L0, res = rest_lengths_for_pose(model, q, bilateral=bilateral)
        except ModelError as e:
            raise ModelError(f"the pose at t = {t:g} s of the ch. 8 motion: {e}") from None
        out.append(OperatingPoint(float(t), np.asarray(q, float), L0, res.tensions))
    return out


def multibody_placement_data(model: Tensegrity, ops: int | None = None, bilateral: bool = False, zeta=0.01):
    """The placement data of a free-platform structure (module docstring) and notes: a model with rest
    lengths at its home (tension-only, ``ops`` None or 1); one without at ``ops`` instants of the motion
    (default 5, the thesis's Table 16), held by inverse statics, tension-only unless ``bilateral``.

    Args:
        model: the structure (a platform on a free joint).
        ops: the number of operating points (None: 1 with rest lengths, else 5).
        bilateral: cables may push.
        zeta: the modal damping ratio(s).

    Returns:
        ``(data, notes)``: one :class:`~tensdrake.placement.gramian.ModalData` per operating point.

    Raises:
        ModelError: settings that do not fit the model, or poses its cables cannot hold.
    """
    has_rest = all(c.rest_length is not None for c in model.cables)
    if has_rest:
        if bilateral or ops not in (None, 1):
            raise ModelError(f"{model.name}: its own rest lengths hold its home, tension-only; it is placed there "
                             f"(--ops and --bilateral belong to a structure held by inverse statics, such as the "
                             f"thesis's manipulator)")
        data, notes = multibody_modal_data(model, zeta)
        return [data], notes
    count = THESIS_OPERATING_POINTS if ops is None else ops
    try:
        points = motion_operating_points(model, count, bilateral)
    except ModelError as e:
        if bilateral:
            raise
        raise ModelError(f"{e}: give --bilateral (the thesis's model, whose cables may push)") from None
    data, residual, skew = [], 0.0, 0.0
    for op in points:
        d, notes = multibody_modal_data(model, zeta, op, bilateral)
        data.append(d)
        residual = max(residual, notes["home_acceleration_residual"])
        skew = max(skew, notes["stiffness_skew_rel"])
    pushing = {f"t = {op.time_s:g} s": [model.cables[k].name for k in np.flatnonzero(op.tensions < 0)]
               for op in points}
    notes = {"operating_points": f"{count} pose(s) of the ch. 8 motion at rest (t = "
                                 f"{', '.join(f'{op.time_s:g}' for op in points)} s), held by inverse-statics rest "
                                 f"lengths (multibody linearisation: the nodal FEM refuses a free platform)",
             "operating_times_s": [op.time_s for op in points],
             "cable_law": "bilateral" if bilateral else "tension-only", "home_acceleration_residual": residual,
             "stiffness_skew_rel": skew, "slack_cables": [], "pushing_cables": pushing}
    return data, notes


def self_consistent_placement(model: Tensegrity, place, max_rounds: int = 8, ops: int | None = None,
                              bilateral: bool = False):
    """Place, move the piezo stacks to the choice, and place again on the moved structure (the stacks
    change the stiffness, hence the modes the criteria weigh) until the choice repeats.

    ``place(data)`` chooses on the operating points' :class:`ModalData` (a list, from
    :func:`multibody_placement_data` with ``ops`` and ``bilateral``) and returns (1-based cable numbers,
    record). Returns (rounds, status): each round's ``piezo_cables`` (where the stacks were), ``chosen``
    and ``record``; status ``"fixed point"`` (the structure with its stacks on the choice chooses it
    again), ``"cycle"`` (an earlier choice came back) or ``"not converged"`` after ``max_rounds``.

    Args:
        model: the structure.
        place: data -> (1-based cable numbers, record).
        max_rounds: the most rounds (>= 1).
        ops: the number of operating points (see :func:`multibody_placement_data`).
        bilateral: cables may push.

    Returns:
        ``(rounds, status)``.

    Raises:
        ModelError: ``max_rounds`` < 1.
    """
    if max_rounds < 1:
        raise ModelError(f"placement rounds must be >= 1 (got {max_rounds})")
    stacks = sorted(k + 1 for k, c in enumerate(model.cables) if c.actuation == "piezo")
    structure, rounds, seen = model, [], set()
    for _ in range(max_rounds):
        data, _ = multibody_placement_data(structure, ops, bilateral)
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
