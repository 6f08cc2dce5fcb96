"""Cables drawn in Meshcat so that a recording replays them.

Meshcat does not record ``SetLineSegments``; it records transforms and properties. So each cable is a
unit object (a thin cylinder of length 1 along z, centred at the origin) at ``/cables/<name>``, placed
with ``SetTransform`` at the cable's midpoint, z along the cable, and stretched with
``SetProperty(path, "scale", [1, 1, L])``, both with ``time_in_recording`` = the context time.

Colour shows tension. Meshcat animations cannot change a material's colour, so every cable carries a
few coloured children and exactly one is visible (the ``visible`` property *is* recorded):

* ``slack``  thinner, dark grey: tension zero (a tension-only cable gone slack),
* ``push``   green: negative tension (only bilateral cables can push; green is off the blue-red scale),
* ``taut0`` .. ``taut{n-1}``  blue -> red as tension rises to ``tension_scale``.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import Cylinder, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus, LeafSystem

SLACK_RGBA = Rgba(0.25, 0.25, 0.25, 1.0)   # opaque: a see-through grey vanished into the background
PUSH_RGBA = Rgba(0.1, 0.75, 0.2, 1.0)
SLACK_RADIUS = 0.6                          # x the taut radius
ROOT = "/cables"


def frame_view(meshcat, points, distance: float = 1.1) -> None:
    """Point Meshcat's camera at the structure (bounding box of ``points``) from a raised oblique view
    and hide the origin axes (their blue line looks like a cable). Both are kept in recordings.

    Args:
        meshcat: the Meshcat instance.
        points: the structure's points (any shape with 3 columns), m.
        distance: the camera's distance, in units of the bounding box's diagonal.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo)) or 1.0
    view = np.array([1.2, -1.6, 1.3])   # high enough to see the top platform from above
    meshcat.SetCameraPose(centre + distance * size * view / np.linalg.norm(view), centre)
    meshcat.SetProperty("/Axes", "visible", False)
    # the ground grid sits at z = 0, where nothing stands: in headless renders of recordings it showed
    # edge-on across the top platform, as if the structure hung under a floor
    meshcat.SetProperty("/Grid", "visible", False)


def tension_rgba(fraction: float) -> Rgba:
    """Blue (0) -> red (1).

    Args:
        fraction: the tension over the scale, clipped to [0, 1].

    Returns:
        The colour.
    """
    f = float(np.clip(fraction, 0.0, 1.0))
    return Rgba(f, 0.15, 1.0 - f, 1.0)


class CableVisuals(LeafSystem):
    """Draws every cable in ``meshcat`` from the plant's body poses and the cable tensions.

    Inputs ``body_poses`` (the plant's abstract pose list) and ``tensions`` (n). ``attachments`` is a
    :class:`tensdrake.systems.cables.CableAttachments`. ``tension_scale`` (N) is drawn fully red; None takes
    1.5 x the largest |tension| at initialisation. ``radius`` (m) of a taut cable; None: 0.4 % of the
    structure's size at initialisation. ``n_bins``: how many taut colours.

    Args:
        meshcat: the Meshcat instance to draw in.
        attachments: the cable ends (:class:`tensdrake.systems.cables.CableAttachments`).
        names: the cables' names (one per cable).
        publish_period: s between frames (> 0).
        tension_scale: N, the tension drawn fully red (None: from the start).
        radius: m, a taut cable's radius (None: from the structure's size).
        n_bins: the number of taut colours (>= 1).

    Raises:
        ValueError: a setting out of range, or as many names as cables not given.
    """

    def __init__(self, meshcat, attachments, names, publish_period: float = 1.0 / 64.0,
                 tension_scale: float | None = None, radius: float | None = None, n_bins: int = 8):
        super().__init__()
        self._meshcat = meshcat
        self._att = attachments
        self._names = list(names)
        n = len(self._names)
        if attachments.num_cables != n:
            raise ValueError(f"CableVisuals: {n} cable names for {attachments.num_cables} cables")
        if tension_scale is not None and not tension_scale > 0:
            raise ValueError(f"CableVisuals: tension_scale must be positive (got {tension_scale})")
        if not publish_period > 0:
            raise ValueError(f"CableVisuals: publish_period must be positive (got {publish_period})")
        if radius is not None and not radius > 0:
            raise ValueError(f"CableVisuals: radius must be positive (got {radius})")
        if isinstance(n_bins, bool) or not isinstance(n_bins, (int, np.integer)) or n_bins < 1:
            raise ValueError(f"CableVisuals: n_bins must be a positive int (got {n_bins!r})")
        self._tension_scale = tension_scale
        self._scale_now = tension_scale
        self._radius = radius
        self._n_bins = int(n_bins)
        self._shown = np.full(n, -1)
        self._poses_port = self.DeclareAbstractInputPort("body_poses", Value([RigidTransform()]))
        self._tension_port = self.DeclareVectorInputPort("tensions", n)
        self._ready = False
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareInitializationPublishEvent(self._initialise)
        self.DeclareForcedPublishEvent(self._publish)  # diagram.ForcedPublish(context): show a pose

    # -- the objects ---------------------------------------------------------------------------
    def paths(self) -> list[str]:
        """The cables' Meshcat paths.

        Returns:
            One path per cable, in cable order.
        """
        return [f"{ROOT}/{name}" for name in self._names]

    def _children(self) -> list[str]:
        return ["slack", "push"] + [f"taut{k}" for k in range(self._n_bins)]

    def _ends(self, context) -> tuple[np.ndarray, np.ndarray]:
        poses = self._poses_port.Eval(context)
        att = self._att
        return (np.array([poses[int(i)].multiply(p) for i, p in zip(att.body_a, att.p_a)]),
                np.array([poses[int(i)].multiply(p) for i, p in zip(att.body_b, att.p_b)]))

    def _initialise(self, context):
        xa, xb = self._ends(context)
        if self._radius is None:
            pts = np.vstack([xa, xb])
            size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0
            radius = 0.004 * size
        else:
            radius = self._radius
        t = np.asarray(self._tension_port.Eval(context), dtype=float)
        if self._tension_scale is None:
            self._scale_now = max(1.5 * float(np.max(np.abs(t), initial=0.0)), 1e-6)
        for path in self.paths():
            self._meshcat.Delete(path)
            self._meshcat.SetObject(f"{path}/slack", Cylinder(SLACK_RADIUS * radius, 1.0), SLACK_RGBA)
            self._meshcat.SetObject(f"{path}/push", Cylinder(radius, 1.0), PUSH_RGBA)
            for k in range(self._n_bins):
                self._meshcat.SetObject(f"{path}/taut{k}", Cylinder(radius, 1.0),
                                        tension_rgba((k + 0.5) / self._n_bins))
        self._shown[:] = -1
        self._ready = True
        self._draw(context.get_time(), xa, xb, t, all_children=True)
        return EventStatus.Succeeded()

    def _publish(self, context):
        if not self._ready:  # a forced publish before any simulation
            return self._initialise(context)
        xa, xb = self._ends(context)
        t = np.asarray(self._tension_port.Eval(context), dtype=float)
        self._draw(context.get_time(), xa, xb, t)
        return EventStatus.Succeeded()

    def _bin(self, tension: float) -> int:
        """Index into _children(): 0 slack, 1 push, 2.. taut bins."""
        tol = 1e-9 * self._scale_now
        if abs(tension) <= tol:
            return 0
        if tension < 0:
            return 1
        return 2 + int(np.clip(tension / self._scale_now * self._n_bins, 0, self._n_bins - 1))

    def _draw(self, time: float, xa: np.ndarray, xb: np.ndarray, tensions: np.ndarray,
              all_children: bool = False) -> None:
        mc = self._meshcat
        children = self._children()
        for i, path in enumerate(self.paths()):
            d = xb[i] - xa[i]
            length = float(np.linalg.norm(d))
            # z along the cable (the cylinder is symmetric: its turn about z does not matter)
            R = RotationMatrix.MakeFromOneVector(d, 2) if length > 1e-10 else RotationMatrix()
            # transform first: a live set_transform resets the scale
            mc.SetTransform(path, RigidTransform(R, 0.5 * (xa[i] + xb[i])), time_in_recording=time)
            mc.SetProperty(path, "scale", [1.0, 1.0, max(length, 1e-9)], time_in_recording=time)
            k = self._bin(tensions[i])
            if all_children:
                for c, child in enumerate(children):
                    mc.SetProperty(f"{path}/{child}", "visible", c == k, time_in_recording=time)
            elif k != self._shown[i]:
                mc.SetProperty(f"{path}/{children[self._shown[i]]}", "visible", False, time_in_recording=time)
                mc.SetProperty(f"{path}/{children[k]}", "visible", True, time_in_recording=time)
            self._shown[i] = k
