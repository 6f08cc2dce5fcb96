"""A Drake MultibodyPlant built from a :class:`~tensdrake.model.Tensegrity`, and the plant + cables diagram.

The plant reproduces :mod:`tensdrake.kinematics` exactly: the same body frames (struts at their centre,
z along node0 -> node1; platforms at their centroid), the same joint kinds, coordinates and zero
conventions, and default positions equal to ``Kinematics(model).q0`` so the plant's default state *is*
the model configuration. Drake numbers its generalised coordinates by tree topology, not in model
order; :class:`ModelPlant` maps between the two (``q_index``), and everything this package returns
(equilibria, simulation logs) is in model order.

Joint kinds become Drake joints as follows (F = joint frame on the parent, M = frame on the child):

==================  ==========================================================================
``universal``       UniversalJoint, R_FM = Rx(q0) Ry(q1)
``ball``            BallRpyJoint, R_FM = Rz(yaw) Ry(pitch) Rx(roll)
``revolute``        RevoluteJoint about ``axes[0]``
``ball_on_line``    PrismaticJoint to a massless slider body, then BallRpyJoint
``ball_on_plane``   two PrismaticJoints (plane tangents of :func:`kinematics.plane_axes`), then ball
``free``            RpyFloatingJoint (6 q = 6 v: linearisation sees no quaternion); a *driven* free
                    joint (``driven_joints``) is the same joint with the caller's two dampings
``weld``            WeldJoint
==================  ==========================================================================

Joint damping (``Joint.damping``) acts on every coordinate of its joint (N m s/rad on rotations, N s/m
on slides). For ball and free joints Drake's generalised velocities are angular velocities, not rpy
rates (``MakeVelocityToQDotMap`` relates them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import Convex, Cylinder, InMemoryMesh, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ApplyMultibodyPlantConfig,
    DiscreteContactApproximation,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    BallRpyJoint,
    BodyIndex,
    FixedOffsetFrame,
    LinearBushingRollPitchYaw,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    RpyFloatingJoint,
    SpatialInertia,
    UniversalJoint,
    WeldJoint,
)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder

from tensdrake.inertia import cylinder_inertia, platform_inertia, platform_mass
from tensdrake.kinematics import Kinematics
from tensdrake.model import WORLD, ModelError, Platform, Strut, Tensegrity
from tensdrake.systems.cable_visuals import CableVisuals, frame_view
from tensdrake.systems.cables import CableAttachments, CableForces, joint_tree

STRUT_RGBA = np.array([0.55, 0.35, 0.2, 1.0])
PLATFORM_RGBA = np.array([0.6, 0.65, 0.7, 0.9])


@dataclass
class ModelPlant:
    """A finalised plant built from a model, with the maps between model and Drake numbering.

    Args:
        model: the structure.
        plant: the finalised MultibodyPlant.
        scene_graph: its SceneGraph (None without visuals: nothing to draw, no contact).
        kinematics: the structure's :class:`~tensdrake.kinematics.Kinematics`.
        bodies: model body name -> Drake RigidBody.
        body_indices: model body name -> BodyIndex (int).
        joints: model joint name -> its Drake joints (``ball_on_line``: [slide, ball]).
        attachments: the cable ends (:class:`tensdrake.systems.cables.CableAttachments`).
        q_index: the plant position index of each model coordinate.
        v_index: the plant velocity index of each model velocity.
        node_bodies: the BodyIndex carrying each node (0 = the world).
        node_local: each node in that body's frame, m.
    """
    model: Tensegrity
    plant: MultibodyPlant
    scene_graph: object
    kinematics: Kinematics
    bodies: dict[str, object]            # model body name -> RigidBody
    body_indices: dict[str, int]         # model body name -> BodyIndex (int)
    joints: dict[str, list]              # model joint name -> Drake joints (ball_on_line: [slide, ball])
    attachments: object                  # tensdrake.systems.cables.CableAttachments
    q_index: np.ndarray                  # plant position index of each model coordinate
    v_index: np.ndarray                  # plant velocity index of each model joint velocity
    node_bodies: np.ndarray | None = None   # BodyIndex carrying each node (0 = world)
    node_local: np.ndarray | None = None    # node in that body's frame

    @property
    def num_positions(self) -> int:
        """The number of generalised coordinates."""
        return self.plant.num_positions()

    # -- model order <-> Drake order ------------------------------------------------------------
    def q_to_plant(self, q_model) -> np.ndarray:
        """Coordinates in model order -> Drake's order.

        Args:
            q_model: the coordinates, model order.

        Returns:
            The same coordinates in the plant's order.
        """
        q = np.asarray(q_model)
        out = np.zeros(self.plant.num_positions(), dtype=q.dtype)
        out[self.q_index] = q
        return out

    def q_from_plant(self, q_plant) -> np.ndarray:
        """Coordinates in Drake's order -> model order.

        Args:
            q_plant: the plant's positions.

        Returns:
            The same coordinates in model order.
        """
        return np.asarray(q_plant)[self.q_index]

    def v_to_plant(self, v_model) -> np.ndarray:
        """Velocities in model order -> Drake's order.

        Args:
            v_model: the generalised velocities, model order.

        Returns:
            The same velocities in the plant's order.
        """
        v = np.asarray(v_model)
        out = np.zeros(self.plant.num_velocities(), dtype=v.dtype)
        out[self.v_index] = v
        return out

    def v_from_plant(self, v_plant) -> np.ndarray:
        """Velocities in Drake's order -> model order.

        Args:
            v_plant: the plant's velocities.

        Returns:
            The same velocities in model order.
        """
        return np.asarray(v_plant)[self.v_index]

    def set_positions(self, plant_context, q_model) -> None:
        """Set the plant's positions from model-order coordinates.

        Args:
            plant_context: the plant's context.
            q_model: the coordinates, model order.
        """
        self.plant.SetPositions(plant_context, self.q_to_plant(q_model))

    def positions(self, plant_context) -> np.ndarray:
        """The plant's positions in model order.

        Args:
            plant_context: the plant's context.

        Returns:
            The coordinates, model order.
        """
        return self.q_from_plant(self.plant.GetPositions(plant_context))

    def velocities(self, plant_context) -> np.ndarray:
        """The plant's velocities in model order.

        Args:
            plant_context: the plant's context.

        Returns:
            The generalised velocities, model order.
        """
        return self.v_from_plant(self.plant.GetVelocities(plant_context))

    def node_positions(self, plant_context) -> np.ndarray:
        """The node positions from the plant's body poses.

        Args:
            plant_context: the plant's context.

        Returns:
            Positions, (n_nodes, 3), world frame, m.
        """
        x = np.empty((len(self.node_bodies), 3))
        for i, (b, r) in enumerate(zip(self.node_bodies, self.node_local)):
            X = self.plant.EvalBodyPoseInWorld(plant_context, self.plant.get_body(BodyIndex(int(b))))
            x[i] = X.multiply(r)
        return x


# --------------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------------

def _polygon_prism_obj(radius: float, sides: int, thickness: float, phase: float) -> str:
    """A regular prism (``sides`` corners at ``radius``) centred at the origin, as OBJ text."""
    ang = phase + 2.0 * math.pi * np.arange(sides) / sides
    lines = []
    for z in (-thickness / 2.0, thickness / 2.0):
        lines += [f"v {radius * math.cos(a):.9g} {radius * math.sin(a):.9g} {z:.9g}" for a in ang]
    n = sides
    lines.append("f " + " ".join(str(k + 1) for k in reversed(range(n))))       # bottom, normal -z
    lines.append("f " + " ".join(str(n + k + 1) for k in range(n)))             # top, normal +z
    for k in range(n):
        a, b = k + 1, (k + 1) % n + 1
        lines.append(f"f {a} {b} {n + b} {n + a}")
    return "\n".join(lines) + "\n"


def platform_shape(p: Platform):
    """Visual shape of a platform: a hexagonal or triangular prism (convex mesh) or a disk.

    Args:
        p: the platform.

    Returns:
        The Drake shape (``Convex`` or ``Cylinder``).
    """
    if p.shape == "hexagon":     # width across flats -> circumradius width / sqrt(3)
        obj = _polygon_prism_obj(p.width / math.sqrt(3.0), 6, p.thickness, 0.0)
    elif p.shape == "triangle":  # width = 2 x circumradius
        obj = _polygon_prism_obj(p.width / 2.0, 3, p.thickness, math.pi / 2.0)
    else:
        return Cylinder(p.width / 2.0, p.thickness)
    return Convex(InMemoryMesh(mesh_file=MemoryFile(obj, ".obj", f"{p.name}_{p.shape}")))


def _spatial_inertia(mass: float, moments) -> SpatialInertia:
    return SpatialInertia.MakeFromCentralInertia(mass, np.zeros(3), RotationalInertia(*map(float, moments)))


# --------------------------------------------------------------------------------------------------
# The plant
# --------------------------------------------------------------------------------------------------

def build_plant(builder: DiagramBuilder, model: Tensegrity, time_step: float = 0.0,
                visuals: bool = True, discrete_contact_approximation: str | None = None,
                sampled_output_ports: bool | None = None, loop_stiffness: float | None = None,
                driven_joints: dict[str, object] | None = None,
                plant_config: MultibodyPlantConfig | None = None, kinematics: Kinematics | None = None) -> ModelPlant:
    """Add a MultibodyPlant (+ SceneGraph) of ``model`` to ``builder`` and finalise it.

    ``time_step`` 0 gives a continuous plant (modal analysis, linearisation); > 0 a discrete one.
    ``visuals`` registers illustration geometry (struts as cylinders, platforms as plates).
    ``sampled_output_ports`` (discrete only; Drake's default True): False gives live output ports,
    which ``Linearize`` of a discrete plant needs (docs/design.md).
    ``loop_stiffness`` (N/m): the bushings that close the model's loops in a continuous plant
    (default :func:`loop_bushing_stiffness`); a discrete plant closes them with SAP ball constraints.
    ``driven_joints``: {free joint name: (angular, translational) damping} for free joints whose motion a
    caller prescribes (``tensdrake.diagrams.disturbances.driven_base_plant``): the joint's
    RpyFloatingJoint damps its angular velocity and its translational velocity by these (N m s/rad,
    N s/m; the discrete plant treats joint damping implicitly). One joint, not a chain of three slides
    and three hinges through massless links: those five extra bodies cost the manipulator's step 22 us.
    ``plant_config``: Drake's ``MultibodyPlantConfig``, every key of it applied (``ApplyMultibodyPlantConfig``;
    its ``time_step`` must be ``time_step``); it replaces the two settings above. ``kinematics``: the
    model's :class:`~tensdrake.kinematics.Kinematics`, when the caller has built it already.

    Args:
        builder: the diagram builder.
        model: the structure.
        time_step: s (0: continuous).
        visuals: register illustration geometry.
        discrete_contact_approximation: ``sap``, ``similar`` or ``lagged`` (None: Drake's default).
        sampled_output_ports: a discrete plant's sampled output ports (None: Drake's default).
        loop_stiffness: N/m, the loop bushings of a continuous plant (None: :func:`loop_bushing_stiffness`).
        driven_joints: free joint name -> (angular, translational) damping, or None.
        plant_config: Drake's ``MultibodyPlantConfig``, or None.
        kinematics: the model's :class:`~tensdrake.kinematics.Kinematics`, or None (built here).

    Returns:
        The :class:`ModelPlant`, its default positions the model configuration.

    Raises:
        ModelError: a bad time step, contact approximation, driven joint, loop stiffness or plant config.
    """
    driven_joints = dict(driven_joints or {})
    if not (time_step >= 0.0 and math.isfinite(time_step)):
        raise ModelError(f"time step must be >= 0 and finite (got {time_step})")
    approximation = _approximation(discrete_contact_approximation) if discrete_contact_approximation else None
    if visuals:
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    else:
        # nothing to draw and no contact: no SceneGraph (every leaf system costs the step loop ~0.5 us)
        plant, scene_graph = builder.AddSystem(MultibodyPlant(time_step)), None
        plant.set_name("plant")
    if plant_config is not None:
        if float(plant_config.time_step) != float(time_step):
            raise ModelError(f"plant config time_step {plant_config.time_step} s is not the plant's {time_step} s")
        try:
            ApplyMultibodyPlantConfig(plant_config, plant)
        except RuntimeError as e:
            raise ModelError(f"plant config: {str(e).splitlines()[0]}") from None
        sampled_output_ports = None      # the config's own
    elif approximation is not None and time_step > 0:
        plant.set_discrete_contact_approximation(approximation)
    kin = Kinematics(model) if kinematics is None else kinematics
    names = kin.body_names

    bodies = {}
    for name in names:
        b = model.body(name)
        if isinstance(b, Strut):
            length = model.strut_length(b)
            mass = model.strut_mass(b)
            inertia = cylinder_inertia(mass, b.diameter, length)
        else:
            mass, inertia = platform_mass(b), platform_inertia(b)
        body = plant.AddRigidBody(name, _spatial_inertia(mass, inertia))
        bodies[name] = body
        if visuals:
            shape = Cylinder(b.diameter / 2.0, length) if isinstance(b, Strut) else platform_shape(b)
            plant.RegisterVisualGeometry(body, RigidTransform(), shape, f"{name}_visual",
                                         STRUT_RGBA if isinstance(b, Strut) else PLATFORM_RGBA)

    def frame_of(body_name: str):
        return plant.world_frame() if body_name == WORLD else bodies[body_name].body_frame()

    # Joint frames come from tensdrake.kinematics (one computation of where each joint sits): F on the
    # parent at the joint node, M on the child such that the joint's own rotation at q0 reproduces the
    # model configuration.
    drake_joints: dict[str, list] = {}
    for j in model.joints:
        if j.kind == "free" and j.parent != WORLD:
            raise ModelError(f"joint {j.name!r}: a free joint must have the world as parent in the plant "
                             f"(its position coordinates are world coordinates)")
        jf = kin.joint_frames[j.name]
        X_PF = RigidTransform(RotationMatrix(jf.R_PF), jf.p_PF)
        X_CM = RigidTransform(RotationMatrix(jf.R_off.T), -jf.r_child)   # M's origin is the joint point
        axes_F = list(jf.axes)
        F = plant.AddFrame(FixedOffsetFrame(f"{j.name}_F", frame_of(j.parent), X_PF))
        M = plant.AddFrame(FixedOffsetFrame(f"{j.name}_M", bodies[j.child].body_frame(), X_CM))
        d = float(j.damping)
        made = []
        if j.kind == "weld":
            made.append(plant.AddJoint(WeldJoint(j.name, F, M, RigidTransform())))
        elif j.kind == "universal":
            made.append(plant.AddJoint(UniversalJoint(j.name, F, M, d)))
        elif j.kind == "ball":
            made.append(plant.AddJoint(BallRpyJoint(j.name, F, M, d)))
        elif j.kind == "revolute":
            made.append(plant.AddJoint(RevoluteJoint(j.name, F, M, axes_F[0], d)))
        elif j.kind == "free" and j.name in driven_joints:
            made.append(plant.AddJoint(RpyFloatingJoint(j.name, F, M, *_dampings(j.name, driven_joints[j.name]))))
        elif j.kind == "free":
            made.append(plant.AddJoint(RpyFloatingJoint(j.name, F, M, d, d)))
        else:  # ball_on_line / ball_on_plane: slide(s) through massless slider bodies, then a ball
            slides = axes_F   # ball_on_line: the line; ball_on_plane: the plane's two tangents
            prev = F
            for s, axis in enumerate(slides):
                slider = plant.AddRigidBody(f"{j.name}_slider{s}", SpatialInertia.Zero())
                made.append(plant.AddJoint(PrismaticJoint(f"{j.name}_slide{s}", prev, slider.body_frame(), axis,
                                                          damping=d)))
                prev = slider.body_frame()
            made.append(plant.AddJoint(BallRpyJoint(f"{j.name}_ball", prev, M, d)))
        drake_joints[j.name] = made

    unknown = set(driven_joints) - {j.name for j in model.joints if j.kind == "free"}
    if unknown:
        raise ModelError(f"{model.name}: driven joints must be free joints of the model (got {sorted(unknown)})")
    _close_loops(plant, model, kin, bodies, time_step, loop_stiffness)
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(model.gravity, float))
    if sampled_output_ports is not None and time_step > 0:
        plant.SetUseSampledOutputPorts(bool(sampled_output_ports))
    plant.Finalize()

    # model coordinate k <-> plant position index
    q_index, v_index = [], []
    for j in model.joints:
        for dj in drake_joints[j.name]:
            q_index += range(dj.position_start(), dj.position_start() + dj.num_positions())
            v_index += range(dj.velocity_start(), dj.velocity_start() + dj.num_velocities())
    q_index, v_index = np.array(q_index, dtype=int), np.array(v_index, dtype=int)
    if len(q_index) != model.dof or plant.num_positions() != model.dof:
        raise AssertionError(f"plant has {plant.num_positions()} positions, model {model.dof}")

    mp = ModelPlant(model, plant, scene_graph, kin, bodies,
                    {n: int(b.index()) for n, b in bodies.items()}, drake_joints, None, q_index, v_index)
    plant.SetDefaultPositions(mp.q_to_plant(kin.q0))

    # nodes on bodies: the kinematics' carriers and body-frame points, as BodyIndex values (0 = world)
    mp.node_bodies = np.array([0 if b < 0 else int(bodies[names[b]].index()) for b in kin.node_body], dtype=int)
    mp.node_local = kin.node_local
    mp.attachments = cable_attachments(mp)
    return mp


def _dampings(name: str, damping) -> tuple[float, float]:
    """(angular, translational) damping of a driven free joint, checked."""
    damping = np.asarray(damping, float).ravel()
    if damping.shape != (2,) or not np.all(np.isfinite(damping)) or np.any(damping < 0):
        raise ModelError(f"driven joint {name!r}: an angular and a translational damping, finite and >= 0, "
                         f"needed (got {damping})")
    return float(damping[0]), float(damping[1])


def _approximation(name: str):
    table = {"sap": DiscreteContactApproximation.kSap, "similar": DiscreteContactApproximation.kSimilar,
             "lagged": DiscreteContactApproximation.kLagged}
    if name not in table:
        raise ModelError(f"discrete contact approximation must be one of {sorted(table)} (got {name!r})")
    return table[name]


LOOP_STIFFNESS_FACTOR = 1e3   # loop bushings: this many times the stiffest cable (k_s / L0)
LOOP_DAMPING_RATIO = 0.5


def loop_bushing_stiffness(model: Tensegrity) -> float:
    """Translational stiffness (N/m) of the bushings that close loops in a continuous plant: stiff enough
    that the loop stays closed to ~1e-3 of the cable stretch, soft enough to integrate. Their modes are
    constraint artefacts far above the structure's own (they grow as sqrt(stiffness)).

    Args:
        model: the structure.

    Returns:
        The stiffness, N/m: ``LOOP_STIFFNESS_FACTOR`` x the stiffest cable's k_s / L0.
    """
    L = model.cable_lengths()
    k = max((c.specific_stiffness / (c.rest_length or l) for c, l in zip(model.cables, L)), default=1e3)
    return LOOP_STIFFNESS_FACTOR * k


def _close_loops(plant, model: Tensegrity, kin, bodies, time_step: float, stiffness: float | None) -> None:
    """Loop-closing ball joints: SAP ball constraints (discrete) or stiff linear bushings (continuous).

    Both bodies are model bodies, never the world (a constraint on the world body segfaults, docs/design.md).
    """
    if not model.loops:
        return
    index = {b: i for i, b in enumerate(kin.body_names)}
    x0 = model.positions()
    k = loop_bushing_stiffness(model) if stiffness is None else float(stiffness)
    if not (math.isfinite(k) and k > 0):
        raise ModelError(f"loop stiffness must be positive (got {k})")
    if time_step > 0:
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)  # constraints need SAP
    for j in model.loops:
        ends = []
        for side in (j.child, j.parent):
            i = index[side]
            ends.append(kin.body_R0[i].T @ (x0[model.node_index(j.node)] - kin.body_p0[i]))
        a, b = bodies[j.child], bodies[j.parent]
        if time_step > 0:
            plant.AddBallConstraint(a, ends[0], b, ends[1])
        else:
            m = min(plant.get_body(a.index()).default_mass(), plant.get_body(b.index()).default_mass())
            c = 2.0 * LOOP_DAMPING_RATIO * math.sqrt(k * m)
            fa = plant.AddFrame(FixedOffsetFrame(f"{j.name}_A", a.body_frame(), RigidTransform(ends[0])))
            fb = plant.AddFrame(FixedOffsetFrame(f"{j.name}_B", b.body_frame(), RigidTransform(ends[1])))
            plant.AddForceElement(LinearBushingRollPitchYaw(fa, fb, np.zeros(3), np.zeros(3), np.full(3, k),
                                                            np.full(3, c)))


def cable_attachments(mp: ModelPlant):
    """The cable ends as (body index, point in body frame) pairs for :class:`tensdrake.systems.cables.CableForces`.

    Args:
        mp: the plant.

    Returns:
        The :class:`tensdrake.systems.cables.CableAttachments`.
    """
    ij = mp.model.cable_node_indices()
    return CableAttachments(body_a=mp.node_bodies[ij[:, 0]].copy(), p_a=mp.node_local[ij[:, 0]].copy(),
                            body_b=mp.node_bodies[ij[:, 1]].copy(), p_b=mp.node_local[ij[:, 1]].copy(),
                            num_bodies=mp.plant.num_bodies())


# --------------------------------------------------------------------------------------------------
# Plant + cables (+ Meshcat) diagram
# --------------------------------------------------------------------------------------------------

@dataclass
class ModelDiagram:
    """The plant + cables (+ Meshcat) diagram (:func:`build_diagram`).

    Args:
        diagram: the built diagram (None until the caller builds, from :func:`add_model`).
        model_plant: the plant.
        cables: the cable-force system.
        rest_lengths: the constant rest lengths fed to the cables, m (None: the model's).
        bilateral: cables may push.
        meshcat_visualizer: the bodies' visualiser (None without Meshcat).
        cable_visuals: the cables' visualiser (None without Meshcat).
    """
    diagram: object
    model_plant: ModelPlant
    cables: object                     # the CableForces system
    rest_lengths: np.ndarray | None    # constant rest lengths fed to the cables (None: the model's)
    bilateral: bool
    meshcat_visualizer: object = None
    cable_visuals: object = None

    @property
    def plant(self) -> MultibodyPlant:
        """The MultibodyPlant."""
        return self.model_plant.plant

    @property
    def model(self) -> Tensegrity:
        """The structure."""
        return self.model_plant.model


def add_generalized_forces(builder: DiagramBuilder, plant: MultibodyPlant, port) -> None:
    """Feed ``port`` (nv generalised forces) into the plant's applied-generalised-force input, summed in C++
    (an Adder) with whatever already feeds it: the cables, a base servo and a wrench's J^T w can each be
    added, in any order, without knowing of the others.

    Args:
        builder: the diagram builder.
        plant: the plant.
        port: an output port of nv generalised forces (N, N m).

    Raises:
        ModelError: the plant's input is exported from the diagram.
    """
    target = plant.get_applied_generalized_force_input_port()
    if not builder.IsConnectedOrExported(target):
        builder.Connect(port, target)
        return
    key = next((k for k in builder.connection_map() if k[0] is plant and int(k[1]) == int(target.get_index())), None)
    if key is None:
        raise ModelError("the plant's applied-generalised-force input is exported from the diagram: sum the "
                         "forces outside it")
    system, index = builder.connection_map()[key]
    previous = system.get_output_port(int(index))
    builder.Disconnect(previous, target)
    adder = builder.AddSystem(Adder(2, plant.num_velocities()))
    builder.Connect(previous, adder.get_input_port(0))
    builder.Connect(port, adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), target)


def add_cables(builder: DiagramBuilder, mp: ModelPlant, bilateral: bool = False, rest_lengths=None,
               fast: bool = True, forces_to_plant: bool = True, forces: str = "generalized"):
    """Add the cable system, wired to the plant; constant rest lengths when given. Returns the system.

    The cables read the plant's state vector and return generalised forces into the plant's
    applied-generalised-force port (``forces="generalized"``, the fast way: one Python callback per
    step; summed with other generalised forces by :func:`add_generalized_forces`, so use that function
    for any other source of them, before or after this one) or spatial forces into its
    applied-spatial-force port (``forces="spatial"``).
    Constant rest lengths become the cable system's own (its "rest_lengths" input stays free for a
    controller): a constant source feeding the port would make Drake copy them in at every step.
    ``forces_to_plant=False`` leaves both force outputs ("generalized_forces", "spatial_forces") for the
    caller to combine with other applied forces.

    Args:
        builder: the diagram builder.
        mp: the plant.
        bilateral: cables may push.
        rest_lengths: constant rest lengths, m, cable order (None: the model's).
        fast: the cables' float kernel: True (the fastest available), False, ``numba`` or ``numpy``
            (see :class:`tensdrake.systems.cables.CableForces`).
        forces_to_plant: connect the forces to the plant.
        forces: ``generalized`` or ``spatial``.

    Returns:
        The cable system (:class:`tensdrake.systems.cables.CableForces`).

    Raises:
        ModelError: an unknown ``forces``, bad rest lengths, or a cable without rest length.
    """
    if forces not in ("generalized", "spatial"):
        raise ModelError(f"cable forces go to the plant as 'generalized' or 'spatial' forces (got {forces!r})")
    model = mp.model
    if rest_lengths is not None:
        model = model.with_rest_lengths(_check_rest_lengths(model, rest_lengths))
    elif any(c.rest_length is None for c in model.cables):
        missing = [c.name for c in model.cables if c.rest_length is None]
        raise ModelError(f"{model.name}: cables {', '.join(missing)} have no rest length; give rest lengths "
                         f"(e.g. from inverse statics)")
    plant = mp.plant
    cables = builder.AddSystem(CableForces(model, mp.attachments, joint_tree(plant), bilateral=bilateral, fast=fast))
    cables.set_name("cables")
    builder.Connect(plant.get_state_output_port(), cables.GetInputPort("plant_state"))
    if forces_to_plant and forces == "generalized":
        add_generalized_forces(builder, plant, cables.GetOutputPort("generalized_forces"))
    elif forces_to_plant:
        builder.Connect(cables.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    return cables


def _check_rest_lengths(model: Tensegrity, rest_lengths) -> np.ndarray:
    """Rest lengths as a float vector in cable order, each finite and positive, and longer than its
    piezo stack (a passive segment of positive length, eq. 9.20; the cable system checks the same at
    run time, this names the cable before anything is built)."""
    try:
        rl = np.asarray(rest_lengths, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ModelError(f"{model.name}: rest lengths must be numbers (got {rest_lengths!r})") from None
    if rl.shape != (len(model.cables),):
        raise ModelError(f"{model.name}: {rl.size} rest lengths given for {len(model.cables)} cables")
    for c, L0 in zip(model.cables, rl):
        floor = c.piezo.rest_length if c.piezo else 0.0
        if not (math.isfinite(L0) and L0 > floor):
            raise ModelError(f"{model.name}: rest length {float(L0)!r} m of cable {c.name} must be finite and positive"
                             + (f", above its piezo stack's rest length {floor} m" if c.piezo else ""))
    return rl


def add_model(builder: DiagramBuilder, model: Tensegrity, time_step: float = 0.0, bilateral: bool = False,
              rest_lengths=None, meshcat=None, visuals: bool | None = None, fast: bool = True,
              publish_period: float = 1.0 / 64.0, tension_scale: float | None = None,
              discrete_contact_approximation: str | None = None) -> ModelDiagram:
    """Add plant + cables (+ Meshcat) to ``builder`` (see :func:`build_diagram`); ``diagram`` is None
    until the caller builds.

    A discrete plant gets live output ports: Drake's default samples every output port (poses,
    velocities, accelerations, reaction and contact forces) at every step, about a quarter of the
    manipulator's step, while the state and poses this diagram reads are the same either way.

    Args:
        builder: the diagram builder.
        model: the structure.
        time_step: s (0: continuous).
        bilateral: cables may push.
        rest_lengths: constant rest lengths, m, cable order (None: the model's).
        meshcat: a Meshcat instance to draw in, or None.
        visuals: register illustration geometry (None: when drawing).
        fast: the cables' float kernel: True (the fastest available), False, ``numba`` or ``numpy``
            (see :class:`tensdrake.systems.cables.CableForces`).
        publish_period: s between Meshcat frames.
        tension_scale: N, the tension drawn red (None: 1.5 x the largest at the start).
        discrete_contact_approximation: ``sap``, ``similar`` or ``lagged`` (None: Drake's default).

    Returns:
        The :class:`ModelDiagram` (``diagram`` None).

    Raises:
        ModelError: bad rest lengths or plant settings.
    """
    mp = build_plant(builder, model, time_step, visuals=(meshcat is not None) if visuals is None else visuals,
                     discrete_contact_approximation=discrete_contact_approximation,
                     sampled_output_ports=False if time_step > 0 else None)
    rl = None if rest_lengths is None else _check_rest_lengths(model, rest_lengths)
    cables = add_cables(builder, mp, bilateral=bilateral, rest_lengths=rl, fast=fast)
    viz = cviz = None
    if meshcat is not None:
        params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=publish_period)
        viz = MeshcatVisualizer.AddToBuilder(builder, mp.scene_graph, meshcat, params)
        cviz = builder.AddSystem(CableVisuals(meshcat, mp.attachments, [c.name for c in model.cables],
                                              publish_period=publish_period, tension_scale=tension_scale))
        frame_view(meshcat, model.positions())
        cviz.set_name("cable_visuals")
        builder.Connect(mp.plant.get_body_poses_output_port(), cviz.GetInputPort("body_poses"))
        builder.Connect(cables.GetOutputPort("tensions"), cviz.GetInputPort("tensions"))
    return ModelDiagram(None, mp, cables, rl, bilateral, viz, cviz)


def build_diagram(model: Tensegrity, time_step: float = 0.0, bilateral: bool = False, rest_lengths=None,
                  meshcat=None, visuals: bool | None = None, fast: bool = True,
                  publish_period: float = 1.0 / 64.0, tension_scale: float | None = None,
                  discrete_contact_approximation: str | None = None) -> ModelDiagram:
    """Plant + cable forces (+ Meshcat: bodies through MeshcatVisualizer, cables through CableVisuals).

    The plant's state goes to the cables, generalised forces back; ``rest_lengths`` (in
    cable order) are fed as constants, else the cable system uses the model's rest lengths.
    ``tension_scale`` (N) is the tension drawn red; default: 1.5 x the largest tension at the start.

    Args:
        model: the structure.
        time_step: s (0: continuous).
        bilateral: cables may push.
        rest_lengths: constant rest lengths, m, cable order (None: the model's).
        meshcat: a Meshcat instance to draw in, or None.
        visuals: register illustration geometry (None: when drawing).
        fast: the cables' float kernel: True (the fastest available), False, ``numba`` or ``numpy``
            (see :class:`tensdrake.systems.cables.CableForces`).
        publish_period: s between Meshcat frames.
        tension_scale: N, the tension drawn red.
        discrete_contact_approximation: ``sap``, ``similar`` or ``lagged`` (None: Drake's default).

    Returns:
        The :class:`ModelDiagram`, built.

    Raises:
        ModelError: bad rest lengths or plant settings.
    """
    builder = DiagramBuilder()
    md = add_model(builder, model, time_step, bilateral, rest_lengths, meshcat, visuals, fast, publish_period,
                   tension_scale, discrete_contact_approximation)
    md.diagram = builder.Build()
    md.diagram.set_name(f"{model.name}_diagram")
    return md
