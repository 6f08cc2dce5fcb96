"""Where the disturbances of ``systems.disturbances`` enter the plant: the top wrench and the driven base.

* :func:`apply_top_wrench`: ``disturbance.top_wrench`` ([Fx..Tz], the thesis's order) becomes a spatial
  force on the top platform through :class:`systems.platform_io.BodyWrench` (the one conversion to
  Drake's SpatialForce(tau, f)), merged with other spatial forces (the cables') by an
  ``ExternallyAppliedSpatialForceMultiplexer`` in front of the plant's one applied-spatial-force port,
  as in ``diagrams.linearization``.
* :func:`driven_base_plant`: the plant with the base platform on a *driven* free joint (three slides and
  three hinges, ``build_plant(driven_joints=...)``) whose actuators are PD-controlled by the discrete
  plant itself. SAP treats these PD forces implicitly, so the servo can be far stiffer than the step
  would allow an explicit force: the base follows ``base.command`` (``systems.disturbances``: [pose
  offset (x, y, z, rx, ry, rz), rate] at t + h, since the implicit PD reaches its target at the step's
  end) about the home pose. One AffineSystem maps the command to the plant's desired-state port
  (reorder to the joint's [roll, pitch, yaw, x, y, z], add the home coordinates), and a constant
  feed-forward on the actuation port carries the whole structure's weight (and its moment about the
  base origin), which the cables pass down to the base at equilibrium: no Python in the step loop.

Gains: k_p = m_i (2 pi f)^2, k_d = 2 zeta m_i (2 pi f) per base coordinate, m_i the diagonal of the mass
matrix at home on that coordinate, f the config's ``drive_frequency`` (default 50 kHz). Measured on the
manipulator (thesis base noise, h = 1.05e-4 s; tests/test_disturbances.py, benchmarks/bench_disturbances.py):
RMS tracking error 0.2 % of the RMS base motion at 50 kHz, 0.5 % at 20 kHz, 9-15 % at 2 kHz or when the
command is not led by one step; the error falls as 1 / f. The PD constraints make the SAP step
dearer (see the benchmark for the ratio).

Without base motion keep the welded base of ``build_plant``: passive and undisturbed runs are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource

from systems.disturbances import BaseMotion, validate
from systems.platform_io import BodyWrench
from tensdrake.model import JOINT_DOF
from tensdrake.model import ModelError, Tensegrity

from .linearization import movable_base
from .plant import ModelPlant, build_plant


def apply_top_wrench(builder, mp: ModelPlant, wrench_port, body: str = "upper", other_forces=()) -> None:
    """Apply the 6-vector ``wrench_port`` ([Fx..Tz], world frame, at ``body``'s frame origin) to ``body``,
    merged with the abstract spatial-force ports ``other_forces``, into the plant's spatial-force port."""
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
    model_plant: ModelPlant      # its model has the base on a free joint (``joint``)
    command: object              # InputPort: base.state (12) = [x, y, z, rx, ry, rz offsets; their rates]
    joint: str                   # the driven joint's name
    coordinates: np.ndarray      # model coordinate indices of that joint ([roll, pitch, yaw, x, y, z])
    home: np.ndarray             # its coordinates at home
    stiffness: np.ndarray        # k_p per coordinate (N/m, N m/rad), model order
    damping: np.ndarray          # k_d per coordinate


# base.state's pose order [x, y, z, rx, ry, rz] -> the free joint's [roll, pitch, yaw, x, y, z]
_POSE_TO_JOINT = np.array([3, 4, 5, 0, 1, 2])


def driven_base_plant(builder, model: Tensegrity, time_step: float, config: BaseMotion | None = None,
                      **build_plant_options) -> DrivenBase:
    """The plant of ``model`` (see ``build_plant``) whose one world-welded body follows ``base.command``.

    Needs a discrete plant (``time_step`` > 0: the PD is SAP's implicit one). ``config`` gives the
    servo's frequency and damping ratio (default BaseMotion()). Connect ``command`` to the
    ``base.command`` port of ``systems.disturbances.add_base_motion``, built with the same period.
    The plant's actuation port carries the weight feed-forward (an Adder in front of it if a controller
    needs actuators too).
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
    mp = build_plant(builder, free_model, time_step, driven_joints=(joint,), **build_plant_options)
    plant = mp.plant
    coords = _joint_coordinates(free_model, joint)
    context = plant.CreateDefaultContext()
    m = np.diag(plant.CalcMassMatrix(context))[mp.v_index[coords]]
    w = 2.0 * np.pi * float(config.drive_frequency)
    kp, kd = m * w * w, 2.0 * float(config.drive_damping_ratio) * m * w
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    for a, p, d in zip(actuators, kp, kd):   # actuator order = the joint's coordinate order
        a.set_controller_gains(PdControllerGains(p=float(p), d=float(d)))
    home = np.asarray(mp.kinematics.q0, float)[coords]
    # [q_d; v_d] (actuator order [roll, pitch, yaw, x, y, z]) = D command + [home; 0]
    D = np.zeros((12, 12))
    D[np.arange(6), _POSE_TO_JOINT] = 1.0
    D[6 + np.arange(6), 6 + _POSE_TO_JOINT] = 1.0
    to_desired = builder.AddSystem(AffineSystem(D=D, y0=np.concatenate([home, np.zeros(6)])))
    to_desired.set_name("base.desired_state")
    builder.Connect(to_desired.get_output_port(),
                    plant.get_desired_state_input_port(plant.GetModelInstanceByName("DefaultModelInstance")))
    base_body = next(j.child for j in free_model.joints if j.name == joint)
    weight = builder.AddSystem(ConstantVectorSource(_weight_feedforward(mp, base_body, context)))
    weight.set_name("base.weight_feedforward")
    builder.Connect(weight.get_output_port(), plant.get_actuation_input_port())
    return DrivenBase(mp, to_desired.get_input_port(), joint, coords, home, kp, kd)


def _weight_feedforward(mp: ModelPlant, base: str, context) -> np.ndarray:
    """The actuator forces [roll, pitch, yaw, x, y, z] that carry the whole structure's weight at home:
    minus the total gravity force and its moment about the base origin (at home the hinge axes are the
    world axes through it). Exact when the rest of the structure is at equilibrium there, since cable
    and joint forces are internal."""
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
