"""All cables of a tensegrity as one Drake system (thesis appendix B force law, ch. 8.1 wiring).

:class:`CableForces` reads the plant's state vector [q, v], finds each cable's end points, length L and
rate dL/dt by the joint tree's own kinematics, evaluates the one force law and returns the generalised
forces J^T t for the plant's applied-generalised-force port (or, on request, the aggregated spatial
forces for its applied-spatial-force port). The equations are :mod:`tensdrake.tree_kernels`'.

Ports (by name; n = number of cables, nq/nv = the plant's positions/velocities):

* inputs ``plant_state`` (nq + nv, ``plant.get_state_output_port()``) and the optional vectors (n)
  ``rest_lengths`` (commanded L0; unconnected: the model's), ``strokes`` (piezo stroke delta, m;
  unconnected: 0) and ``stroke_rates`` (d delta/dt; unconnected: 0); ``intact`` (n; unconnected: all 1)
  multiplies each cable's passive stiffness k_s and damping b_s: 0 is a snapped cable, whose force is
  exactly zero (``tensdrake.systems.faults`` drives it).
* outputs ``generalized_forces`` (nv, for ``plant.get_applied_generalized_force_input_port()``),
  ``tensions`` (n, N, positive pulls), ``lengths`` (n, m), ``length_rates`` (n, m/s), and
  ``spatial_forces`` (List[ExternallyAppliedSpatialForce], one per body carrying a cable end, world
  excluded, moments about the body origin, for ``plant.get_applied_spatial_force_input_port()``).

It is a small Diagram: one Python LeafSystem (:class:`CableEvaluator_`) computes everything into one
vector and a Demultiplexer (C++) splits it into the named ports. Drake caches that one vector per
context, so the plant reading the forces and a controller reading the tensions cost ONE Python
callback per step, whatever reads what.

Two computations, one result:

* the *generic* path: numpy on float or object (AutoDiffXd) arrays
  (:func:`tensdrake.tree_kernels.generic_cable_state`); what AutoDiffXd (``Linearize``,
  ``FirstOrderTaylorApproximation``) runs.
* the *fast* path (T = float, ``fast=True``): the same equations as one numba-compiled loop
  (:func:`tensdrake.tree_kernels.cable_kernel`). Without numba it falls back to the generic code on
  float arrays. The two agree to 1e-12 on every catalog structure (tests/test_cable_paths.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem_, ValueProducer
from pydrake.systems.primitives import Demultiplexer
from pydrake.systems.scalar_conversion import TemplateSystem

from tensdrake import cable_law
from tensdrake.model import Tensegrity
from tensdrake.tree_kernels import JOINT_KINDS, CableWorkspace, JointTree, cable_kernel, generic_cable_state, set_commands

try:  # as in tree_kernels: the cables run (on the numpy kernels) without numba
    import numba
except ImportError:  # pragma: no cover
    numba = None

WORLD_BODY = 0  # BodyIndex of the world in every MultibodyPlant
FAST_KERNELS = ("numba", "numpy") if cable_kernel is not None else ("numpy",)
OUTPUTS = ("generalized_forces", "tensions", "lengths", "length_rates")  # the packed vector, in order
INPUTS = ("plant_state", "rest_lengths", "strokes", "stroke_rates", "intact")


# --------------------------------------------------------------------------------------------------
# Where the cable ends sit, and the tree they sit on
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CableAttachments:
    """Cable ends in body frames: end a of cable i sits at ``p_a[i]`` in body ``body_a[i]``.

    Body numbers are a MultibodyPlant's BodyIndex values (0 = world); ``num_bodies`` is
    ``plant.num_bodies()``, the length of the plant's pose and velocity port vectors.
    Arrays are copied and made read-only; bad shapes or indices raise ``ValueError``.

    Args:
        body_a: BodyIndex (int) of each cable's end a.
        p_a: end a in that body's frame, (n, 3), m.
        body_b: BodyIndex (int) of each cable's end b.
        p_b: end b in that body's frame, (n, 3), m.
        num_bodies: ``plant.num_bodies()``.
    """
    body_a: np.ndarray
    p_a: np.ndarray
    body_b: np.ndarray
    p_b: np.ndarray
    num_bodies: int

    def __post_init__(self):
        if isinstance(self.num_bodies, bool) or not isinstance(self.num_bodies, (int, np.integer)) \
                or self.num_bodies < 1:
            raise ValueError(f"CableAttachments: num_bodies must be a positive int (plant.num_bodies()), "
                             f"got {self.num_bodies!r}")
        object.__setattr__(self, "num_bodies", int(self.num_bodies))
        n = None
        for end in ("a", "b"):
            body = _as_index_array(getattr(self, f"body_{end}"), f"body_{end}")
            p = np.array(getattr(self, f"p_{end}"), dtype=float)
            if n is None:
                n = body.shape[0]
            if body.shape != (n,):
                raise ValueError(f"CableAttachments: body_{end} has {body.shape[0]} entries but body_a has {n}"
                                 " (one body per cable end)")
            if p.shape != (n, 3):
                raise ValueError(f"CableAttachments: p_{end} must have shape ({n}, 3) (a 3-vector per cable), "
                                 f"got {p.shape}")
            if not np.all(np.isfinite(p)):
                raise ValueError(f"CableAttachments: p_{end} must be finite")
            bad = np.flatnonzero((body < 0) | (body >= self.num_bodies))
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"CableAttachments: cable {i + 1} end {end} on body {int(body[i])}, outside "
                                 f"0..{self.num_bodies - 1} (num_bodies = {self.num_bodies})")
            body.flags.writeable = False
            p.flags.writeable = False
            object.__setattr__(self, f"body_{end}", body)
            object.__setattr__(self, f"p_{end}", p)
        if n == 0:
            raise ValueError("CableAttachments: no cables")

    @property
    def num_cables(self) -> int:
        """The number of cables."""
        return int(self.body_a.shape[0])

    def carried_bodies(self) -> np.ndarray:
        """Sorted BodyIndex values (as int) of the bodies, other than the world, that carry a cable end.

        Returns:
            The indices.
        """
        used = np.union1d(self.body_a, self.body_b)
        return used[used != WORLD_BODY]


def _as_index_array(value, what: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1:
        raise ValueError(f"CableAttachments: {what} must be a 1-D array of body indices, got shape {arr.shape}")
    if arr.dtype.kind not in "iu":
        if arr.size and not (arr.dtype.kind == "f" and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr))):
            raise ValueError(f"CableAttachments: {what} must hold integer body indices, got dtype {arr.dtype}")
    return arr.astype(np.int64)




def joint_tree(plant) -> JointTree:
    """The joint tree of a finalised MultibodyPlant as :class:`tensdrake.tree_kernels.JointTree` tables
    (joints ordered parents first; weld offsets folded into F). Raises ValueError naming a joint whose
    kind the state-vector kinematics does not know.

    Args:
        plant: a finalised MultibodyPlant.

    Returns:
        The :class:`tensdrake.tree_kernels.JointTree`.

    Raises:
        ValueError: a plant not finalised, or a joint kind the kinematics does not know.
    """
    if not plant.is_finalized():
        raise ValueError("joint_tree: the plant must be finalised")
    joints = [plant.get_joint(j) for j in plant.GetJointIndices()]
    for J in joints:
        if J.type_name() not in JOINT_KINDS:
            raise ValueError(f"CableForces: joint {J.name()!r} is a {J.type_name()!r} joint; the state-vector "
                             f"kinematics knows {', '.join(JOINT_KINDS)}")
    order, placed, pending = [], {WORLD_BODY}, list(joints)
    while pending:
        ready = [J for J in pending if int(J.parent_body().index()) in placed]
        if not ready:
            raise ValueError("CableForces: the plant's joints do not form a tree rooted at the world")
        for J in ready:
            order.append(J)
            placed.add(int(J.child_body().index()))
            pending.remove(J)
    rows = {k: [] for k in ("kind", "parent", "child", "q_start", "v_start", "X_PF", "X_MC", "axis")}
    for J in order:
        kind = J.type_name()
        X_PF = J.frame_on_parent().GetFixedPoseInBodyFrame()
        if kind == "weld":
            X_PF = X_PF @ J.X_FM()
        X_MC = J.frame_on_child().GetFixedPoseInBodyFrame().inverse()
        axis = (J.revolute_axis() if kind == "revolute" else J.translation_axis() if kind == "prismatic"
                else np.zeros(3))
        for key, value in (("kind", JOINT_KINDS.index(kind)), ("parent", int(J.parent_body().index())),
                           ("child", int(J.child_body().index())), ("q_start", J.position_start()),
                           ("v_start", J.velocity_start()), ("X_PF", X_PF.GetAsMatrix34()),
                           ("X_MC", X_MC.GetAsMatrix34()), ("axis", axis)):
            rows[key].append(value)
    return JointTree(**rows, num_bodies=plant.num_bodies(), num_positions=plant.num_positions(),
                     num_velocities=plant.num_velocities())


# --------------------------------------------------------------------------------------------------
# The evaluator: one Python LeafSystem, one packed output
# --------------------------------------------------------------------------------------------------

@TemplateSystem.define("CableEvaluator_", T_list=(float, AutoDiffXd))
def CableEvaluator_(T):

    class Impl(LeafSystem_[T]):
        """Inputs as :class:`CableForces`; output ``packed`` = [generalized forces, tensions, lengths,
        length rates], and ``spatial_forces``.

        ``fast``: True uses the fastest float kernel available (numba, else numpy); "numba" or
        "numpy" pick one ("numpy" is the generic code on float arrays); False runs the generic path.
        AutoDiffXd always runs the generic path. The compiled path keeps its buffers in a cache entry
        of each context (contexts never share numbers).

        Args:
            model: the structure (its cables' laws and rest lengths).
            attachments: where the cable ends sit (:class:`CableAttachments`).
            tree: :func:`joint_tree` of the plant the attachments refer to.
            bilateral: cables may push (the thesis's model).
            fast: True (the fastest float kernel available), ``numba``, ``numpy`` or False (the generic path).
            converter: Drake's scalar converter (None: the default).
        """

        def _construct(self, model: Tensegrity, attachments: CableAttachments, tree: JointTree,
                       bilateral: bool = False, fast=True, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(model, Tensegrity):
                raise ValueError(f"CableForces: model must be a tensdrake Tensegrity, got {type(model).__name__}")
            if not isinstance(attachments, CableAttachments):
                raise ValueError("CableForces: attachments must be a CableAttachments, got "
                                 f"{type(attachments).__name__}")
            if not isinstance(tree, JointTree):
                raise ValueError(f"CableForces: tree must be a JointTree (tensdrake.systems.cables.joint_tree(plant)), "
                                 f"got {type(tree).__name__}")
            if fast not in (True, False, "numba", "numpy"):
                raise ValueError(f"CableForces: fast must be True, False, 'numba' or 'numpy' (got {fast!r})")
            if fast == "numba" and cable_kernel is None:
                raise ValueError("CableForces: fast='numba' asked for but numba is not installed")
            n = len(model.cables)
            if attachments.num_cables != n:
                raise ValueError(f"CableForces: model {model.name!r} has {n} cables but the attachments describe "
                                 f"{attachments.num_cables}")
            if attachments.num_bodies != tree.num_bodies:
                raise ValueError(f"CableForces: the attachments count {attachments.num_bodies} bodies, the tree "
                                 f"{tree.num_bodies}")
            if tree.num_velocities == 0:
                raise ValueError("CableForces: the plant has no velocities (every body welded): no cable can move")
            self.model, self.attachments, self.tree = model, attachments, tree
            self.bilateral, self.fast = bool(bilateral), fast
            self._use_numba = T is float and cable_kernel is not None and fast in (True, "numba")
            self._params = cable_law.cable_parameters(model)
            self._names = [c.name for c in model.cables]
            self._missing = [c.name for c in model.cables if c.rest_length is None]
            self._rest = np.array([np.nan if c.rest_length is None else c.rest_length for c in model.cables])
            self._zeros = np.zeros(n)
            nx, nv = tree.num_positions + tree.num_velocities, tree.num_velocities
            self._x = self.DeclareVectorInputPort("plant_state", nx)
            self._inputs = [self.DeclareVectorInputPort(name, n) for name in INPUTS[1:4]]
            self._intact = self.DeclareVectorInputPort("intact", n)
            self._sizes = (nv, n, n, n)
            if self._use_numba:
                # Per-context kernel buffers (a context's own numbers), refreshed when ``intact`` changes.
                # The commands are written into them by the step's own callback: in a closed loop they
                # change every step, and a cache entry of their own cost a second, nested Python call.
                template = CableWorkspace(tree, attachments.body_a, attachments.p_a, attachments.body_b,
                                          attachments.p_b, self._params, self._rest, self.bilateral)
                self._buffers = self.DeclareCacheEntry(
                    "kernel buffers", ValueProducer(allocate=lambda: AbstractValue.Make(template.copy()),
                                                    calc=self._calc_buffers),
                    prerequisites_of_calc={self.input_port_ticket(self._intact.get_index())})
                # read-only like the input ports' views: one argument type for every call of set_commands
                self._defaults = tuple(_read_only(a) for a in (self._rest, self._zeros, self._zeros))
            # inputs only (no time, no parameters): what the numbers depend on, so a time advance alone
            # (a publish after the step) reuses the step's evaluation
            self._kernel = None    # cable_kernel's compiled overload for the step loop's argument types
            self.DeclareVectorOutputPort("packed", nv + 3 * n,
                                         self._calc_packed_compiled if self._use_numba else self._calc_packed,
                                         prerequisites_of_calc={self.all_input_ports_ticket()})
            # Templates for the force output: body_index and p_BoBq_B fixed, F_Bq_W filled per call
            # (set_value copies them into the port's std::vector).
            self._carried = attachments.carried_bodies()
            self._SpatialForce = SpatialForce_[T]  # template lookups are slow: resolve once
            self._force_templates = []
            for b in self._carried:
                f = ExternallyAppliedSpatialForce_[T]()
                f.body_index = BodyIndex(int(b))
                f.p_BoBq_B = np.zeros(3)
                self._force_templates.append(f)
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: Value[list[ExternallyAppliedSpatialForce_[T]]](list(self._force_templates)),
                self._calc_spatial_forces, prerequisites_of_calc={self.all_input_ports_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.model, other.attachments, other.tree, other.bilateral, other.fast,
                            converter=converter)

        # -- inputs ----------------------------------------------------------------------------
        def _commands(self, context):
            """(L0, delta, delta_dot): the inputs where connected (or fixed), else the defaults; the rest
            lengths checked (a passive segment of positive length, eq. 9.20)."""
            L0, delta, delta_dot = (port.Eval(context) if port.HasValue(context) else default
                                    for port, default in zip(self._inputs, (self._rest, self._zeros, self._zeros)))
            values = np.array([x if isinstance(x, float) else x.value() for x in L0]) if T is AutoDiffXd else L0
            ok = values > self._params[2]  # False for NaN too
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                self._refuse_rest_length(context, i, values[i])
            return np.asarray(L0), np.asarray(delta), np.asarray(delta_dot)

        def _params_now(self, context):
            """(k_s, b_s, l_a00, c_a), the passive segment's k_s and b_s times the ``intact`` input if connected."""
            if not self._intact.HasValue(context):
                return self._params
            e = self._intact.Eval(context)
            return (self._params[0] * e, self._params[1] * e) + tuple(self._params[2:])

        def _calc_buffers(self, context, abstract_value):
            # the passive segment's k_s and b_s times ``intact`` (a cable snap), when it is connected
            w = abstract_value.get_mutable_value()
            k_s, b_s = self._params_now(context)[:2]
            w.cable_consts[:, 6], w.cable_consts[:, 7] = k_s, b_s

        def _workspace(self, context):
            """The context's kernel buffers with the command inputs written in (views of the input
            vectors, one compiled pass that writes and checks them), the defaults where unconnected."""
            w = self._buffers.Eval(context)
            (p0, p1, p2), (d0, d1, d2) = self._inputs, self._defaults      # no per-step containers
            h0, h1, h2 = p0.HasValue(context), p1.HasValue(context), p2.HasValue(context)
            if not (h0 or h1 or h2 or self._missing):
                return w        # the defaults, written when the buffers were made (an input never loses its value)
            i = _set_commands(w.commands, p0.EvalBasicVector(context).get_value() if h0 else d0,
                              p1.EvalBasicVector(context).get_value() if h1 else d1,
                              p2.EvalBasicVector(context).get_value() if h2 else d2, self._params[2])
            if i >= 0:
                self._refuse_rest_length(context, i, w.commands[i, 0])
            return w

        def _run_kernel(self, context):
            """The compiled path: the buffers, one state read, one compiled call; the buffers."""
            buffers = self._workspace(context)
            cable_kernel(self._x.EvalBasicVector(context).get_value(), buffers.ints, buffers.reals)
            return buffers

        def _refuse_rest_length(self, context, i: int, value: float):
            if not self._inputs[0].HasValue(context) and self._missing:
                raise ValueError(f"CableForces: the 'rest_lengths' input is not connected and model "
                                 f"{self.model.name!r} gives no rest length for cable(s) {', '.join(self._missing)}")
            floor = self._params[2][i]
            raise ValueError(f"CableForces: commanded rest length {float(value)!r} m of cable {self._names[i]} must "
                             f"exceed {floor} m (its piezo stack's rest length; 0 for a spool cable)")

        def _generic(self, context):
            att = self.attachments
            return generic_cable_state(self.tree, att.body_a, att.p_a, att.body_b, att.p_b, self._params_now(context),
                                       self._x.Eval(context), *self._commands(context), self.bilateral)

        # -- outputs ---------------------------------------------------------------------------
        def _calc_packed_compiled(self, context, output):
            # the step loop's one Python call, kept to three Drake calls and the compiled kernel: after the
            # plant's step every Python operation runs on cold caches (benchmarks/bench_cable_floor.py)
            buffers = self._workspace(context)
            x = self._x.EvalBasicVector(context).get_value()
            if self._kernel is not None:
                self._kernel(x, buffers.ints, buffers.reals)
            else:
                cable_kernel(x, buffers.ints, buffers.reals)
                self._kernel = _compiled_overload(cable_kernel, x, buffers.ints, buffers.reals)
            output.SetFromVector(buffers.out)

        def _calc_packed(self, context, output):
            # the generic path (AutoDiffXd, or fast=False / no numba); the compiled one is _calc_packed_compiled
            tau, tension, length, rate, _ = self._generic(context)
            output.SetFromVector(np.concatenate([tau, tension, length, rate]))

        def _calc_spatial_forces(self, context, output):
            F = self._run_kernel(context).wrenches if self._use_numba else self._generic(context)[4]
            forces = self._force_templates
            for k, b in enumerate(self._carried):
                forces[k].F_Bq_W = self._SpatialForce(F[b, :6])
            output.set_value(forces)

    return Impl


CableEvaluator = CableEvaluator_[None]  # the float instantiation


def _compiled_overload(kernel, *args):
    """The compiled overload of numba function ``kernel`` for the types of ``args`` (after a call with
    them): the same machine code without numba's per-call type dispatch (~1 us per call, a twentieth of
    the cable system's step). The step loop's arguments keep their types (the state port's float
    vector, the workspace's arrays); anything unexpected keeps the dispatcher."""
    try:
        return kernel.overloads[tuple(numba.typeof(a) for a in args)].entry_point
    except Exception:  # noqa: BLE001 - an optimisation only: numba's internals may move
        return kernel


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def _set_commands(*args):
    """``set_commands`` through its compiled overload for the step loop's argument types (the workspace's
    commands, three read-only vectors, the floors; every call has them): numba's type dispatch costs
    about as much as the copy."""
    global _set_commands
    bad = set_commands(*args)
    overload = _compiled_overload(set_commands, *args)
    if overload is not set_commands:
        _set_commands = overload
    return bad


class CableForces(Diagram):
    """All cables of ``model`` (see the module docstring for ports and paths): an evaluator and a
    Demultiplexer. ``tree`` is :func:`joint_tree` of the plant the ``attachments`` refer to.

    Converts to AutoDiffXd like any diagram (``ToAutoDiffXd``); the evaluator is ``self.evaluator``.

    Args:
        model: the structure (its cables' laws and rest lengths).
        attachments: where the cable ends sit (:class:`CableAttachments`).
        tree: :func:`joint_tree` of the plant the attachments refer to.
        bilateral: cables may push (the thesis's model).
        fast: True (the fastest float kernel available), ``numba``, ``numpy`` or False (the generic path).

    Raises:
        ValueError: arguments of the wrong kind, or a ``fast`` choice that is not there.
    """

    def __init__(self, model: Tensegrity, attachments: CableAttachments, tree: JointTree, bilateral: bool = False,
                 fast=True):
        Diagram.__init__(self)
        b = DiagramBuilder()
        ev = b.AddSystem(CableEvaluator(model, attachments, tree, bilateral=bilateral, fast=fast))
        ev.set_name("evaluator")
        split = b.AddSystem(Demultiplexer(list(ev._sizes)))
        split.set_name("split")
        b.Connect(ev.GetOutputPort("packed"), split.get_input_port())
        for name in INPUTS:
            b.ExportInput(ev.GetInputPort(name), name)
        for k, name in enumerate(OUTPUTS):
            b.ExportOutput(split.get_output_port(k), name)
        b.ExportOutput(ev.GetOutputPort("spatial_forces"), "spatial_forces")
        b.BuildInto(self)
        self.evaluator = ev
        self.model, self.attachments, self.tree = model, attachments, tree
        self.bilateral, self.fast = ev.bilateral, fast
