"""Signals at one body's frame: a 6-vector wrench in, the body's spatial velocity and pose out.

Both are templated (float, AutoDiffXd) so they linearise with the rest of a diagram. They are the
w1 input (force/torque on the top platform) and the z1/z2 outputs (its velocity and angular velocity)
of the chapter-8 plants (Table 15).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform_, RollPitchYaw_
from pydrake.multibody.math import SpatialForce_, SpatialVelocity_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem


@TemplateSystem.define("BodyWrench_")
def BodyWrench_(T):
    class Impl(LeafSystem_[T]):
        """Input ``wrench`` [fx, fy, fz, tx, ty, tz] (N, N m, world frame) applied at the body frame origin;
        output ``spatial_forces`` (a one-element list for the plant's applied-spatial-force port).

        Args:
            body_index: the plant's BodyIndex of the body (int).
            converter: Drake's scalar converter (None: the default).
        """

        def _construct(self, body_index: int, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body_index = int(body_index)
            self.DeclareVectorInputPort("wrench", 6)
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: Value[list[ExternallyAppliedSpatialForce_[T]]]([]), self._calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body_index, converter=converter)

        def _calc(self, context, output):
            w = self.get_input_port(0).Eval(context)
            F = ExternallyAppliedSpatialForce_[T]()
            F.body_index = BodyIndex(self._body_index)
            F.p_BoBq_B = np.zeros(3)
            F.F_Bq_W = SpatialForce_[T](tau=w[3:6], f=w[0:3])
            output.set_value([F])

    return Impl


@TemplateSystem.define("BodyVelocity_")
def BodyVelocity_(T):
    class Impl(LeafSystem_[T]):
        """Input ``body_spatial_velocities`` (the plant's port); output ``velocity`` = [v_WBo (3), w_WB (3)]
        of one body, in the world frame (m/s, rad/s).

        Args:
            body_index: the plant's BodyIndex of the body (int).
            num_bodies: the plant's number of bodies.
            converter: Drake's scalar converter (None: the default).
        """

        def _construct(self, body_index: int, num_bodies: int, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body_index, self._num_bodies = int(body_index), int(num_bodies)
            self._in = self.DeclareAbstractInputPort(
                "body_spatial_velocities", Value[list[SpatialVelocity_[T]]]([SpatialVelocity_[T].Zero()] * num_bodies))
            self.DeclareVectorOutputPort("velocity", 6, self._calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body_index, other._num_bodies, converter=converter)

        def _calc(self, context, output):
            V = self._in.Eval(context)[self._body_index]
            output.SetFromVector(np.concatenate([V.translational(), V.rotational()]))

    return Impl


@TemplateSystem.define("BodyPose_")
def BodyPose_(T):
    class Impl(LeafSystem_[T]):
        """Input ``body_poses`` (the plant's port); output ``pose`` = [roll, pitch, yaw, x, y, z] of one
        body's frame in the world (rad, m; R = Rz Ry Rx): a free joint's coordinates for any body.

        Args:
            body_index: the plant's BodyIndex of the body (int).
            num_bodies: the plant's number of bodies.
            converter: Drake's scalar converter (None: the default).
        """

        def _construct(self, body_index: int, num_bodies: int, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body_index, self._num_bodies = int(body_index), int(num_bodies)
            self._in = self.DeclareAbstractInputPort(
                "body_poses", Value[list[RigidTransform_[T]]]([RigidTransform_[T]()] * num_bodies))
            self.DeclareVectorOutputPort("pose", 6, self._calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body_index, other._num_bodies, converter=converter)

        def _calc(self, context, output):
            X = self._in.Eval(context)[self._body_index]
            rpy = RollPitchYaw_[T](X.rotation()).vector()
            output.SetFromVector(np.concatenate([rpy, X.translation()]))

    return Impl


BodyWrench = BodyWrench_[None]
BodyVelocity = BodyVelocity_[None]
BodyPose = BodyPose_[None]
