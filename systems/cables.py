"""All cables of a tensegrity as one Drake LeafSystem (thesis appendix B force law, ch. 8.1 wiring).

``CableForces_[T]`` (T = float or AutoDiffXd) reads the plant's body poses and spatial velocities, finds
each cable's end points, length L and rate dL/dt, evaluates the one force law
(:func:`tensdrake.cable_law.tension`) and writes ONE aggregated :class:`ExternallyAppliedSpatialForce`
per body that carries a cable end (moments taken about the body origin, expressed in world).

Ports (by name; n = number of cables):

* inputs ``body_poses`` (List[RigidTransform_[T]], ``plant.get_body_poses_output_port()``),
  ``body_spatial_velocities`` (List[SpatialVelocity_[T]]), and the optional vectors (n)
  ``rest_lengths`` (commanded L0; unconnected: the model's), ``strokes`` (piezo stroke delta, m;
  unconnected: 0) and ``stroke_rates`` (d delta/dt; unconnected: 0).
* outputs ``spatial_forces`` (List[ExternallyAppliedSpatialForce_[T]], one per body carrying a cable
  end, world excluded, for ``plant.get_applied_spatial_force_input_port()``), and the vectors (n)
  ``tensions`` (N, positive pulls), ``lengths`` (m), ``length_rates`` (m/s).

Two computations, one result:

* the *generic* path: vectorised numpy on float or object (AutoDiffXd) arrays, calling
  ``cable_law.tension``; it is what AutoDiffXd (``Linearize``, ``FirstOrderTaylorApproximation``) runs.
* the *fast* path (T = float, ``fast=True``): the same arithmetic written as one numba-compiled loop
  (the Python callback is most of a simulation's cost, DESIGN.md). Without numba it falls back to the
  generic code on float arrays. Both agree with the generic path to 1e-12 (tests/test_cables.py).
  The loop carries a transcription of ``cable_law.tension`` (a numba-cached kernel cannot call
  into another module: its cache would not notice that module changing); the tests hold the two
  equal bit for bit, slack and taut, spool and piezo.

Results are computed once per context change into a cache entry that all output ports read, so a
controller reading "tensions" and the plant reading "spatial_forces" cost one evaluation. The checked
rest lengths have their own cache entry, recomputed only when that input changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue, Value
from pydrake.math import RigidTransform_
from pydrake.multibody.math import SpatialForce_, SpatialVelocity_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from tensdrake import cable_law
from tensdrake.model import Tensegrity

try:  # numba is a dependency, but keep the module importable (and correct) without it
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None

WORLD_BODY = 0  # BodyIndex of the world in every MultibodyPlant


# --------------------------------------------------------------------------------------------------
# Where the cable ends sit
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CableAttachments:
    """Cable ends in body frames: end a of cable i sits at ``p_a[i]`` in body ``body_a[i]``.

    Body numbers are a MultibodyPlant's BodyIndex values (0 = world); ``num_bodies`` is
    ``plant.num_bodies()``, the length of the plant's pose and velocity port vectors.
    Arrays are copied and made read-only; bad shapes or indices raise ``ValueError``.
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
        return int(self.body_a.shape[0])

    def carried_bodies(self) -> np.ndarray:
        """Sorted BodyIndex values (as int) of the bodies, other than the world, that carry a cable end."""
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


# --------------------------------------------------------------------------------------------------
# The computation. Inputs per used body slot k (slot 0 is the world: identity pose, zero velocity):
#   M[k] = [R_WB | p_WBo] (3x4), W[k] = [w_WB, v_WBo] (6). Cable ends index slots (sa, sb); carried
#   bodies index rows of the force array (ca, cb; -1 = world, which gets no force).
# --------------------------------------------------------------------------------------------------

def _cross(a, b):
    """Row-wise cross product of (n, 3) arrays; plain arithmetic, so object (AutoDiffXd) arrays work."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                     a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _ends(M, W, slot, p_B):
    """World position, world velocity and arm (R_WB p_B, from the body origin) of the ends in ``slot``."""
    R = M[slot, :, :3]
    arm = R[:, :, 0] * p_B[:, 0:1] + R[:, :, 1] * p_B[:, 1:2] + R[:, :, 2] * p_B[:, 2:3]
    position = M[slot, :, 3] + arm
    velocity = W[slot, 3:] + _cross(W[slot, :3], arm)
    return position, velocity, arm


def generic_cable_state(M, W, geom, L0, delta, delta_dot, bilateral):
    """(tension, length, length rate, F) with F the (n_carried, 6) spatial forces [torque, force].

    Works on float or object arrays; the force law is :func:`tensdrake.cable_law.tension`.
    """
    pa, va, arm_a = _ends(M, W, geom.slot_a, geom.p_a)
    pb, vb, arm_b = _ends(M, W, geom.slot_b, geom.p_b)
    d = pb - pa
    length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    # Coincident ends (L = 0, e.g. all bodies at the origin of a default context) have no direction:
    # u = 0, so no force and no rate; such a cable is slack anyway (L < L0).
    u = d / np.where(length > 0.0, length, 1.0)[:, None]
    dv = vb - va
    rate = u[:, 0] * dv[:, 0] + u[:, 1] * dv[:, 1] + u[:, 2] * dv[:, 2]
    T = cable_law.tension(length, rate, L0, delta, delta_dot, geom.k_s, geom.b_s, geom.l_a00, geom.c_a,
                          bilateral=bilateral)
    f_a = T[:, None] * u  # tension pulls end a towards b, end b towards a
    wrench_a = np.concatenate([_cross(arm_a, f_a), f_a], axis=1)
    wrench_b = np.concatenate([_cross(arm_b, -f_a), -f_a], axis=1)
    F = geom.sum_a @ wrench_a + geom.sum_b @ wrench_b
    return T, length, rate, F


def _fast_kernel_py(M, W, slot_a, slot_b, p_a, p_b, carry_a, carry_b, L0, delta, delta_dot,
                    k_s, b_s, l_a00, c_a, bilateral, T, length, rate, F):
    """The generic arithmetic as one loop (compiled by numba). Writes T, length, rate, F in place."""
    F[:, :] = 0.0
    for i in range(slot_a.shape[0]):
        sa, sb = slot_a[i], slot_b[i]
        ax = M[sa, 0, 0] * p_a[i, 0] + M[sa, 0, 1] * p_a[i, 1] + M[sa, 0, 2] * p_a[i, 2]
        ay = M[sa, 1, 0] * p_a[i, 0] + M[sa, 1, 1] * p_a[i, 1] + M[sa, 1, 2] * p_a[i, 2]
        az = M[sa, 2, 0] * p_a[i, 0] + M[sa, 2, 1] * p_a[i, 1] + M[sa, 2, 2] * p_a[i, 2]
        bx = M[sb, 0, 0] * p_b[i, 0] + M[sb, 0, 1] * p_b[i, 1] + M[sb, 0, 2] * p_b[i, 2]
        by = M[sb, 1, 0] * p_b[i, 0] + M[sb, 1, 1] * p_b[i, 1] + M[sb, 1, 2] * p_b[i, 2]
        bz = M[sb, 2, 0] * p_b[i, 0] + M[sb, 2, 1] * p_b[i, 1] + M[sb, 2, 2] * p_b[i, 2]
        dx = (M[sb, 0, 3] + bx) - (M[sa, 0, 3] + ax)
        dy = (M[sb, 1, 3] + by) - (M[sa, 1, 3] + ay)
        dz = (M[sb, 2, 3] + bz) - (M[sa, 2, 3] + az)
        # v = v_WBo + w x arm
        vax = W[sa, 3] + (W[sa, 1] * az - W[sa, 2] * ay)
        vay = W[sa, 4] + (W[sa, 2] * ax - W[sa, 0] * az)
        vaz = W[sa, 5] + (W[sa, 0] * ay - W[sa, 1] * ax)
        vbx = W[sb, 3] + (W[sb, 1] * bz - W[sb, 2] * by)
        vby = W[sb, 4] + (W[sb, 2] * bx - W[sb, 0] * bz)
        vbz = W[sb, 5] + (W[sb, 0] * by - W[sb, 1] * bx)
        L = np.sqrt(dx * dx + dy * dy + dz * dz)
        Ls = L if L > 0.0 else 1.0  # coincident ends: no direction (as in the generic path)
        ux, uy, uz = dx / Ls, dy / Ls, dz / Ls
        Ld = ux * (vbx - vax) + uy * (vby - vay) + uz * (vbz - vaz)
        # cable_law.tension, transcribed (eqs. 9.28, 9.29, 9.39; see the module docstring)
        k = k_s[i] / ((L0[i] - l_a00[i]) + k_s[i] * c_a[i])
        f = k * (L - L0[i] - delta[i]) + b_s[i] * (Ld - delta_dot[i]) / (L0[i] - l_a00[i])
        if not bilateral:
            stretch = L - L0[i] - delta[i]
            if not (stretch > 0.0 and f > 0.0):
                f = 0.0
        T[i] = f
        length[i] = L
        rate[i] = Ld
        fx, fy, fz = f * ux, f * uy, f * uz
        ca, cb = carry_a[i], carry_b[i]
        if ca >= 0:
            F[ca, 0] += ay * fz - az * fy
            F[ca, 1] += az * fx - ax * fz
            F[ca, 2] += ax * fy - ay * fx
            F[ca, 3] += fx
            F[ca, 4] += fy
            F[ca, 5] += fz
        if cb >= 0:
            F[cb, 0] -= by * fz - bz * fy
            F[cb, 1] -= bz * fx - bx * fz
            F[cb, 2] -= bx * fy - by * fx
            F[cb, 3] -= fx
            F[cb, 4] -= fy
            F[cb, 5] -= fz


_fast_kernel_numba = (numba.njit(cache=True, nogil=True, error_model="numpy")(_fast_kernel_py) if numba is not None else None)

FAST_KERNELS = ("numba", "numpy") if numba is not None else ("numpy",)


class _Geometry:
    """Per-system constants: slots, incidence sums and cable parameters (float arrays)."""

    def __init__(self, model: Tensegrity, att: CableAttachments):
        n = len(model.cables)
        if att.num_cables != n:
            raise ValueError(f"CableForces: model {model.name!r} has {n} cables but the attachments describe "
                             f"{att.num_cables}")
        self.n = n
        self.carried = att.carried_bodies()                       # BodyIndex values with a force
        self.used = np.concatenate([[WORLD_BODY], self.carried])  # pose slots; slot 0 = world
        slot_of = {int(b): k for k, b in enumerate(self.used)}
        carry_of = {int(b): k for k, b in enumerate(self.carried)}
        self.slot_a = np.array([slot_of[int(b)] for b in att.body_a], dtype=np.int64)
        self.slot_b = np.array([slot_of[int(b)] for b in att.body_b], dtype=np.int64)
        self.carry_a = np.array([carry_of.get(int(b), -1) for b in att.body_a], dtype=np.int64)
        self.carry_b = np.array([carry_of.get(int(b), -1) for b in att.body_b], dtype=np.int64)
        self.p_a = np.ascontiguousarray(att.p_a)
        self.p_b = np.ascontiguousarray(att.p_b)
        nc = len(self.carried)
        self.sum_a = np.zeros((nc, n))
        self.sum_b = np.zeros((nc, n))
        for i in range(n):
            if self.carry_a[i] >= 0:
                self.sum_a[self.carry_a[i], i] = 1.0
            if self.carry_b[i] >= 0:
                self.sum_b[self.carry_b[i], i] = 1.0
        self.k_s, self.b_s, self.l_a00, self.c_a = cable_law.cable_parameters(model)
        # Default rest lengths (NaN where the model leaves them to a command).
        self.rest_lengths = np.array([np.nan if c.rest_length is None else c.rest_length for c in model.cables])
        self.names = [c.name for c in model.cables]
        self.missing_rest_lengths = [c.name for c in model.cables if c.rest_length is None]


class _Result:
    """Cache value: what every output port reads."""
    __slots__ = ("tension", "length", "rate", "F")

    def __init__(self, n: int, nc: int, dtype=float):
        self.tension = np.zeros(n, dtype=dtype)
        self.length = np.zeros(n, dtype=dtype)
        self.rate = np.zeros(n, dtype=dtype)
        self.F = np.zeros((nc, 6), dtype=dtype)


# --------------------------------------------------------------------------------------------------
# The system
# --------------------------------------------------------------------------------------------------

@TemplateSystem.define("CableForces_", T_list=(float, AutoDiffXd))
def CableForces_(T):

    class Impl(LeafSystem_[T]):
        """All cables of ``model`` as one system (see the module docstring for ports and paths).

        ``fast``: True uses the fastest float kernel available (numba, else numpy); "numba" or
        "numpy" pick one ("numpy" is the generic code on float arrays); False runs the generic path.
        AutoDiffXd always runs the generic path. The float path reuses per-system scratch buffers:
        evaluate one system from one thread at a time (as Python systems are anyway).
        """

        def _construct(self, model: Tensegrity, attachments: CableAttachments, bilateral: bool = False,
                       fast=True, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(model, Tensegrity):
                raise ValueError(f"CableForces: model must be a tensdrake Tensegrity, got {type(model).__name__}")
            if not isinstance(attachments, CableAttachments):
                raise ValueError("CableForces: attachments must be a CableAttachments, got "
                                 f"{type(attachments).__name__}")
            if fast not in (True, False, "numba", "numpy"):
                raise ValueError(f"CableForces: fast must be True, False, 'numba' or 'numpy' (got {fast!r})")
            if fast == "numba" and numba is None:
                raise ValueError("CableForces: fast='numba' asked for but numba is not installed")
            self.model, self.attachments, self.bilateral, self.fast = model, attachments, bool(bilateral), fast
            g = self._geom = _Geometry(model, attachments)
            n, nb, nc = g.n, attachments.num_bodies, len(g.carried)

            # fast="numpy" (or True without numba) is the generic code on float arrays
            self._use_numba = T is float and numba is not None and fast in (True, "numba")
            dtype = float if T is float else object

            self._poses = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform_[T]]](
                [RigidTransform_[T]()] * nb))
            self._velocities = self.DeclareAbstractInputPort(
                "body_spatial_velocities", Value[list[SpatialVelocity_[T]]]([SpatialVelocity_[T].Zero()] * nb))
            self._rest = self.DeclareVectorInputPort("rest_lengths", n)
            self._strokes = self.DeclareVectorInputPort("strokes", n)
            self._stroke_rates = self.DeclareVectorInputPort("stroke_rates", n)
            self._zeros = np.zeros(n)

            # The rest lengths, checked, recomputed only when that input's ticket changes: unconnected,
            # once; connected, whenever the source's output may have changed (for any source, every
            # unrestricted update of a discrete plant). Constant rest lengths therefore belong in the
            # model (diagrams.plant.add_cables does so), a commanded input in this port.
            self._rest_cache = self.DeclareCacheEntry(
                "rest lengths", ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(n, dtype=dtype)),
                                              calc=self._calc_rest_lengths),
                prerequisites_of_calc={self.input_port_ticket(self._rest.get_index())})
            self._cache = self.DeclareCacheEntry(
                "cable state", ValueProducer(allocate=lambda: AbstractValue.Make(_Result(n, nc, dtype)),
                                             calc=self._calc_state),
                prerequisites_of_calc={self.all_input_ports_ticket()})
            deps = {self._cache.ticket()}
            # Templates for the force output: body_index and p_BoBq_B fixed, F_Bq_W filled per call
            # (set_value copies them into the port's std::vector).
            self._SpatialForce = SpatialForce_[T]  # template lookups are slow: resolve once
            self._force_templates = []
            for b in g.carried:
                f = ExternallyAppliedSpatialForce_[T]()
                f.body_index = BodyIndex(int(b))
                f.p_BoBq_B = np.zeros(3)
                self._force_templates.append(f)
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: Value[list[ExternallyAppliedSpatialForce_[T]]](list(self._force_templates)),
                self._calc_spatial_forces, prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("tensions", n, self._calc_tensions, prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("lengths", n, self._calc_lengths, prerequisites_of_calc=deps)
            self.DeclareVectorOutputPort("length_rates", n, self._calc_rates, prerequisites_of_calc=deps)

            # Scratch pose/velocity buffers for the float path (slot 0 stays the world).
            self._M = np.zeros((len(g.used), 3, 4))
            self._M[0, :, :3] = np.eye(3)
            self._W = np.zeros((len(g.used), 6))
            self._used = [int(b) for b in g.carried]  # slots 1.. in order

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.model, other.attachments, other.bilateral, other.fast, converter=converter)

        # -- inputs ------------------------------------------------------------------------------
        def _vector_input(self, port, context, default):
            return port.Eval(context) if port.HasValue(context) else default

        def _calc_rest_lengths(self, context, abstract_value):
            g = self._geom
            if not self._rest.HasValue(context):
                if g.missing_rest_lengths:
                    raise ValueError(f"CableForces: the 'rest_lengths' input is not connected and model "
                                     f"{self.model.name!r} gives no rest length for cable(s) "
                                     f"{', '.join(g.missing_rest_lengths)}")
                abstract_value.set_value(g.rest_lengths)
                return
            L0 = self._rest.Eval(context)
            values = L0 if T is float else np.array([x.value() for x in L0])
            ok = values > g.l_a00  # a passive segment of positive length (eq. 9.20); False for NaN
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                raise ValueError(f"CableForces: commanded rest length {float(values[i])!r} m of cable {g.names[i]} must "
                                 f"exceed {g.l_a00[i]} m (its piezo stack's rest length; 0 for a spool cable)")
            abstract_value.set_value(np.array(L0))

        def _read_bodies(self, context):
            X = self._poses.Eval(context)
            V = self._velocities.Eval(context)
            if T is float:
                M, W = self._M, self._W
            else:
                M = np.zeros(self._M.shape, dtype=object)
                M[0, :, :3] = np.eye(3)
                W = np.zeros(self._W.shape, dtype=object)
            if not self._used:  # every cable end on the world
                return M, W
            M[1:] = [X[b].GetAsMatrix34() for b in self._used]  # ~1 us per body: the pydrake calls
            W[1:] = [V[b].get_coeffs() for b in self._used]      # dominate the fast path
            return M, W

        # -- the cached computation --------------------------------------------------------------
        def _calc_state(self, context, abstract_value):
            res = abstract_value.get_mutable_value()
            g = self._geom
            L0 = self._rest_cache.Eval(context)
            delta = self._vector_input(self._strokes, context, self._zeros)
            delta_dot = self._vector_input(self._stroke_rates, context, self._zeros)
            M, W = self._read_bodies(context)
            if self._use_numba:
                _fast_kernel_numba(M, W, g.slot_a, g.slot_b, g.p_a, g.p_b, g.carry_a, g.carry_b, L0, delta,
                                   delta_dot, g.k_s, g.b_s, g.l_a00, g.c_a, self.bilateral,
                                   res.tension, res.length, res.rate, res.F)
            else:  # generic path; for float with fast="numpy" this is the pure-numpy fallback
                res.tension, res.length, res.rate, res.F = generic_cable_state(
                    M, W, g, L0, delta, delta_dot, self.bilateral)

        def _state(self, context) -> _Result:
            return self._cache.Eval(context)

        # -- outputs -----------------------------------------------------------------------------
        def _calc_spatial_forces(self, context, output):
            F = self._state(context).F
            forces = self._force_templates
            for k in range(len(forces)):
                forces[k].F_Bq_W = self._SpatialForce(F[k])
            output.set_value(forces)

        def _calc_tensions(self, context, output):
            output.SetFromVector(self._state(context).tension)

        def _calc_lengths(self, context, output):
            output.SetFromVector(self._state(context).length)

        def _calc_rates(self, context, output):
            output.SetFromVector(self._state(context).rate)

    return Impl


CableForces = CableForces_[None]  # the float instantiation
