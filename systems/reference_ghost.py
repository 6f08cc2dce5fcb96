"""The reference pose of a platform drawn as a translucent ghost in Meshcat (and in its recordings).

``shape``: a Drake shape (the platform's visual). Input: the reference coordinates (model order, e.g. ``ReferenceTrajectorySource.q_desired``); the
platform hangs on a free joint to the world, whose six coordinates [roll, pitch, yaw, x, y, z] are its
pose (R = Rz(yaw) Ry(pitch) Rx(roll), as Drake's RpyFloatingJoint). Published at ``publish_period``
with ``time_in_recording`` so that a recorded replay shows it next to the real platform.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Rgba
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import LeafSystem

GHOST_RGBA = Rgba(0.2, 0.8, 0.3, 0.35)


class ReferenceGhost(LeafSystem):
    """A translucent copy of a platform drawn where the reference puts it (input ``q_desired``: the
    reference coordinates, model order), published periodically and at initialisation.

    Args:
        meshcat: the Meshcat instance to draw in.
        shape: the platform's Drake shape (e.g. :func:`tensdrake.diagrams.plant.platform_shape`).
        q_names: the coordinates' names, model order.
        joint: the platform's free joint (its roll, pitch, yaw, x, y, z place the ghost).
        publish_period: s between frames.
        path: the Meshcat path of the ghost.
    """

    def __init__(self, meshcat, shape, q_names: list[str], joint: str, publish_period: float = 1.0 / 64.0,
                 path: str = "/reference/platform"):
        LeafSystem.__init__(self)
        start = q_names.index(f"{joint}.roll")
        self._rows = slice(start, start + 6)
        self._meshcat, self._path = meshcat, path
        self._shape = shape
        self.DeclareVectorInputPort("q_desired", len(q_names))
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._publish)
        self._made = False

    def _publish(self, context):
        if not self._made:
            self._meshcat.SetObject(self._path, self._shape, GHOST_RGBA)
            self._made = True
        x = self.get_input_port(0).Eval(context)[self._rows]
        X = RigidTransform(RollPitchYaw(x[0], x[1], x[2]), np.asarray(x[3:6]))
        self._meshcat.SetTransform(self._path, X, context.get_time())
