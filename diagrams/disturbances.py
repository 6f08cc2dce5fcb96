"""Where the disturbances of ``tensdrake.systems.disturbances`` enter the plant: the top wrench and the driven base.

* :func:`apply_top_wrench`: ``disturbance.top_wrench`` ([Fx..Tz], the thesis's order) becomes a spatial
  force on the top platform through :class:`tensdrake.systems.platform_io.BodyWrench` (the one conversion to
  Drake's SpatialForce(tau, f)), merged with other spatial forces (the cables') by an
  ``ExternallyAppliedSpatialForceMultiplexer`` in front of the plant's one applied-spatial-force port,
  as in ``tensdrake.diagrams.linearization``.
* :func:`driven_base_plant`: the plant with the base platform on a *driven* free joint (its
  RpyFloatingJoint, ``build_plant(driven_joints=...)``) moved along ``base.command`` (``systems.
  disturbances``: [pose offset (x, y, z, rx, ry, rz) at t_k; secant rate (pose(t_k+1) - pose(t_k)) / h]
  on each step) about its home pose, by a velocity servo that the discrete plant solves implicitly:
  a very stiff joint damping D on the base's velocities, and the generalised force D v_cmd + K (q_cmd -
  q) + the weight feed-forward. As D grows the step's end velocity tends to v_cmd (the implicit damper
  dominates every other force), so q(t_k+1) = q(t_k) + h N(q) v_cmd = pose(t_k+1): the prescribed motion,
  exact in the limit on the translations. The joint's angular velocity is commanded as the secant rpy
  rates mapped to an angular velocity at the home orientation (:func:`rates_to_velocities`), which N(q)
  maps back exactly at home and to first order in the base's small rotations about it; K removes that
  drift and the round-off's (K = D / (10 h): ~10 steps; stable since the damping is implicit: h^2 K / (m + h D) < 2).
  The feed-forward carries the whole structure's weight and its moment about the base origin, which
  the cables pass down at equilibrium. The force is one AffineSystem of [plant state; command] into the
  applied-generalised-force port: no Python in the step loop and no SAP constraint. (SAP's implicit PD
  actuators track too, 0.2 % at 50 kHz with the command led by one step, but their constraints made
  the step 2.1 x the welded one: benchmarks/bench_disturbances.py, the PD variant at commit e1805bc.)

Gains: D = 2 m (2 pi f) on the rotations and on the translations, m the largest diagonal entry of the
mass matrix at home among the base's three rotations and among its three translations (the joint damps
its angular velocity and its translation each by one number), f the config's ``drive_frequency``
(default 5 MHz: h D / m >= 6300 at h = 1e-4 s). Measured on the manipulator (thesis base noise, h = 1e-4 s;
benchmarks/bench_disturbances.py): see that script's tracking table.

Without base motion keep the welded base of ``build_plant``: passive and undisturbed runs are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, Multiplexer

from tensdrake.model import JOINT_DOF, ModelError, Tensegrity
from tensdrake.systems.disturbances import BaseMotion, validate
from tensdrake.systems.platform_io import BodyWrench
from tensdrake.transforms import movable_base

from .plant import ModelPlant, build_plant


def apply_top_wrench(builder, mp: ModelPlant, wrench_port, body: str = "upper", other_forces=()) -> None:
    """Apply the 6-vector ``wrench_port`` ([Fx..Tz], world frame, at ``body``'s frame origin) to ``body``,
    merged with the abstract spatial-force ports ``other_forces``, into the plant's spatial-force port.

    Args:
        builder: the diagram builder.
        mp: the plant.
        wrench_port: the 6-vector output port, N and N m.
        body: the body it acts on.
        other_forces: other spatial-force output ports for the plant (the cables', ...).

    Raises:
        ModelError: no such body.
    """
    if body not in mp.body_indices:
        raise ModelError(f"{mp.model.name}: no body {body!r} for the top wrench (bodies: {', '.join(mp.body_indices)})")
    wrench = builder.AddSystem(BodyWrench(mp.body_indices[body]))
    wrench.set_name(f"{body}_wrench")
    builder.Connect(wrench_port, wrench.get_input_port())
    ports = [*other_forces, wrench.get_output_port()]
    if len(ports) == 1:
        builder.Connect(ports[0], mp.plant.get_applied_spatial_force_input_port())
        return
    merge = builder.AddSystem(ExternallyAppliedSpatialForceMultiplexer(len(ports)))
    merge.set_name("spatial_forces")
    for i, p in enumerate(ports):
        builder.Connect(p, merge.get_input_port(i))
    builder.Connect(merge.get_output_port(), mp.plant.get_applied_spatial_force_input_port())


@dataclass
class DrivenBase:
    """A plant whose base follows ``base.command`` (:func:`driven_base_plant`).

    Args:
        model_plant: the plant; its model has the base on a free joint (``joint``).
        command: the input port of ``base.command`` (12): [x, y, z, rx, ry, rz offsets; their secant rates].
        joint: the driven joint's name.
        coordinates: that joint's model coordinate indices ([roll, pitch, yaw, x, y, z]).
        home: its coordinates at home (rad, m).
        damping: the servo's damping per velocity, the joint's order (N m s/rad on the angular
            velocity, N s/m on the translation rates).
        stiffness: its stiffness per coordinate (N m/rad, N/m).
        welded_coordinates: the welded model's coordinates (q and v) within this model's, in order.
    """
    model_plant: ModelPlant      # its model has the base on a free joint (``joint``)
    command: object              # InputPort: base.command (12) = [x, y, z, rx, ry, rz offsets; secant rates]
    joint: str                   # the driven joint's name
    coordinates: np.ndarray      # model coordinate indices of that joint ([roll, pitch, yaw, x, y, z])
    home: np.ndarray             # its coordinates at home
    damping: np.ndarray          # D per coordinate (N s/m, N m s/rad), the joint's order
    stiffness: np.ndarray        # K per coordinate (N/m, N m/rad)
    welded_coordinates: np.ndarray   # the welded model's coordinates (q and v) within this model's, in order


# base.command's pose order [x, y, z, rx, ry, rz] -> the free joint's [roll, pitch, yaw, x, y, z]
_POSE_TO_JOINT = np.array([3, 4, 5, 0, 1, 2])
DRIFT_STEPS = 10.0   # K = D / (DRIFT_STEPS h)


def driven_base_plant(builder, model: Tensegrity, time_step: float, config: BaseMotion | None = None,
                      **build_plant_options) -> DrivenBase:
    """The plant of ``model`` (see ``build_plant``) whose one world-welded body follows ``base.command``.

    Needs a discrete plant (``time_step`` > 0: the damping must be implicit). ``config`` gives the
    servo's frequency (default BaseMotion()). Connect ``command`` to the ``base.command`` port of
    ``tensdrake.systems.disturbances.add_base_motion`` built with the same period. The servo drives the plant's
    applied-generalised-force port (put an Adder in front of it if something else needs that port).

    The model of the returned plant has the base's 6 coordinates too (the base joint keeps its place in
    the joint list; for the manipulator they come first: 24 instead of 18): a controller written for
    the welded model reads ``q[welded_coordinates]`` and ``v[welded_coordinates]``. The base's
    velocities are Drake's for its RpyFloatingJoint: the angular velocity, then the x, y, z rates.

    Args:
        builder: the diagram builder.
        model: the structure (one body welded to the world).
        time_step: s (> 0).
        config: the base motion (its ``drive_frequency``), or None (the defaults).
        **build_plant_options: passed to :func:`tensdrake.diagrams.plant.build_plant`.

    Returns:
        The :class:`DrivenBase`.

    Raises:
        ModelError: a continuous plant, or not exactly one body welded to the world.
    """
    config = BaseMotion() if config is None else config
    validate(config, "base motion")
    if not time_step > 0:
        raise ModelError(f"{model.name}: base motion needs a discrete plant (time step > 0, got {time_step})")
    free_model, freed = movable_base(model)
    if len(freed) != 1:
        raise ModelError(f"{model.name}: base motion needs exactly one body welded to the world "
                         f"(found {len(freed)}: {', '.join(freed) or 'none'})")
    joint = freed[0]
    coords = _joint_coordinates(free_model, joint)
    options = {**build_plant_options, "visuals": False}
    # joint damping is set before Finalize: the masses come from a first, undamped build
    probe = build_plant(DiagramBuilder(), free_model, time_step, driven_joints={joint: (0.0, 0.0)}, **options)
    m = np.diag(probe.plant.CalcMassMatrix(probe.plant.CreateDefaultContext()))[probe.v_index[coords]]
    w = 2.0 * (2.0 * np.pi * float(config.drive_frequency))
    D = np.repeat([w * m[:3].max(), w * m[3:].max()], 3)   # the joint's angular and translational damping
    K = D / (DRIFT_STEPS * time_step)
    mp = build_plant(builder, free_model, time_step, driven_joints={joint: (D[0], D[3])}, **build_plant_options)
    plant = mp.plant
    nq, nv = plant.num_positions(), plant.num_velocities()
    home = np.asarray(mp.kinematics.q0, float)[coords]
    qi, vi = mp.q_index[coords], mp.v_index[coords]
    base_body = next(j.child for j in free_model.joints if j.name == joint)
    # tau = M (K (home + pose_cmd - q) + D v_cmd) + weight on the base's velocities, M = coordinate rates
    # -> the joint's velocities at home (identity at rpy = 0); input [x; command]
    M = rates_to_velocities(home[:3])
    gain = np.zeros((nv, nq + nv + 12))
    gain[np.ix_(vi, qi)] = -K[:, None] * M
    gain[np.ix_(vi, nq + nv + _POSE_TO_JOINT)] = K[:, None] * M
    gain[np.ix_(vi, nq + nv + 6 + _POSE_TO_JOINT)] = D[:, None] * M
    offset = np.zeros(nv)
    offset[vi] = (K[:, None] * M) @ home + _weight_feedforward(mp, base_body, plant.CreateDefaultContext())
    inputs = builder.AddSystem(Multiplexer([nq + nv, 12]))
    inputs.set_name("base.servo_inputs")
    servo = builder.AddSystem(AffineSystem(D=gain, y0=offset))
    servo.set_name("base.servo")
    builder.Connect(plant.get_state_output_port(), inputs.get_input_port(0))
    builder.Connect(inputs.get_output_port(), servo.get_input_port())
    builder.Connect(servo.get_output_port(), plant.get_applied_generalized_force_input_port())
    others = np.setdiff1d(np.arange(free_model.dof), coords)
    return DrivenBase(mp, inputs.get_input_port(1), joint, coords, home, D, K, others)


def rates_to_velocities(rpy) -> np.ndarray:
    """The 6 x 6 map from a free joint's coordinate rates [roll, pitch, yaw, x, y, z rates] to its
    RpyFloatingJoint velocities [angular velocity in the parent frame; translation rates] at orientation
    ``rpy`` (identity at rpy = 0). The servo commands the base's velocities through it at home: exact
    there, to first order in the base's small rotations about it.

    Args:
        rpy: roll, pitch, yaw, rad.

    Returns:
        The 6 x 6 matrix.
    """
    M = np.eye(6)
    rpy = RollPitchYaw(np.asarray(rpy, float))
    M[:3, :3] = np.column_stack([rpy.CalcAngularVelocityInParentFromRpyDt(e) for e in np.eye(3)])
    return M


def _weight_feedforward(mp: ModelPlant, base: str, context) -> np.ndarray:
    """The generalised forces of the base's free joint [torque (3), force (3)] that carry the whole
    structure's weight at home: minus the total gravity force and its moment about the base origin.
    Exact when the rest of the structure is at equilibrium there, since cable and joint forces are
    internal."""
    plant = mp.plant
    g = plant.gravity_field().gravity_vector()
    origin = plant.EvalBodyPoseInWorld(context, mp.bodies[base]).translation()
    force, moment = np.zeros(3), np.zeros(3)
    for body in mp.bodies.values():
        mass = body.default_mass()
        com = plant.EvalBodyPoseInWorld(context, body).multiply(body.default_com())
        force += mass * g
        moment += np.cross(com - origin, mass * g)
    return -np.concatenate([moment, force])


def _joint_coordinates(model: Tensegrity, name: str) -> np.ndarray:
    start = 0
    for j in model.joints:
        if j.name == name:
            return np.arange(start, start + JOINT_DOF[j.kind])
        start += JOINT_DOF[j.kind]
    raise ModelError(f"{model.name}: no joint {name!r}")
