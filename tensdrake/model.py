"""Data that describe a tensegrity: nodes, struts, cables, platforms, joints, gravity.

A :class:`Tensegrity` is plain, immutable data. It is validated when it is built (or loaded), and every
error names the element and the rule it breaks (:class:`ModelError`). Geometry is given at one
configuration, the *model configuration* (for the thesis structures: the home pose).

Conventions
-----------
* SI units. Positions in metres, in the world frame, z up.
* A strut's body axis points from ``nodes[0]`` to ``nodes[1]``.
* Cables are numbered in the order given (1-based in files, reports and the command line).
* Joints form a tree rooted at the world: every strut and platform is the child of exactly one joint.
  Joint kinds and their coordinates (the same in the numpy kinematics and the Drake plant):

  ``weld``           0 coordinates.
  ``ball``           3: roll, pitch, yaw of the child relative to the joint frame (R = Rz Ry Rx).
  ``universal``      2: rotation about the joint frame's x, then about the new y (R = Rx Ry).
  ``revolute``       1: rotation about ``axes[0]``.
  ``ball_on_line``   1 + 3: slide of the joint point along ``axes[0]``, then a ball.
  ``ball_on_plane``  2 + 3: slide in the plane with normal ``axes[0]``, then a ball.
  ``free``           6: roll, pitch, yaw, x, y, z (Drake's RpyFloatingJoint order).

  The joint point is the node ``node`` (for ``free`` and ``weld`` it may be omitted). The joint frame
  has orientation ``frame_rpy`` relative to the parent body frame (world for the world).
* ``loops`` are ball joints that close a loop between two bodies (a plate on three strut ends). They
  add constraints, not coordinates. The Drake plant closes them with ball constraints (discrete, SAP)
  or stiff bushings (continuous); the numpy statics work on trees and refuse them.
"""

from __future__ import annotations

import math
from dataclasses import MISSING as _MISSING, dataclass, fields, replace
from typing import Any, Iterable

import numpy as np

from . import checks
from .cable_law import rest_length_for_tension
from .errors import ModelError

Vector3 = tuple[float, float, float]

JOINT_KINDS = ("weld", "ball", "universal", "revolute", "ball_on_line", "ball_on_plane", "free")
JOINT_DOF = {"weld": 0, "ball": 3, "universal": 2, "revolute": 1, "ball_on_line": 4,
             "ball_on_plane": 5, "free": 6}
ACTUATIONS = ("passive", "spool", "piezo")
PLATFORM_SHAPES = ("hexagon", "triangle", "disk")
WORLD = "world"

# A declared strut length may differ from the node distance by this much (relative) and still agree.
LENGTH_TOLERANCE = 1e-6


# --------------------------------------------------------------------------------------------------
# Elements
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Node:
    """A point that elements join.

    Args:
        name: unique among the nodes; cables, struts, joints and attachments refer to it.
        position: world coordinates at the model configuration [x, y, z], m.
    """
    name: str
    position: Vector3


@dataclass(frozen=True)
class Strut:
    """A rigid bar between two nodes (a solid cylinder for its inertia).

    Mass comes from ``mass`` or else from ``density`` x volume.

    Args:
        name: unique among all elements.
        nodes: its two end nodes; the body axis points from the first to the second.
        diameter: of the solid cylinder that gives its inertia, m.
        density: kg/m^3; the mass is density x volume (give this or ``mass``).
        mass: the strut's mass, kg (instead of ``density``).
        length: m; optional and, when given, must agree with the node distance (to ``LENGTH_TOLERANCE``,
            relative).
        axial_stiffness: EA, N, used only by the FEM, where struts are elastic bars; ``None`` means rigid
            there too (a very stiff bar).
    """
    name: str
    nodes: tuple[str, str]
    diameter: float
    density: float | None = None
    mass: float | None = None
    length: float | None = None
    axial_stiffness: float | None = None


@dataclass(frozen=True)
class Piezo:
    """A piezo stack (transducer) in series with a cable (appendix B).

    Stroke sign: positive stroke lengthens the transducer's rest length, which slackens the cable.

    Args:
        stiffness: k_a, the stack's axial stiffness, N/m.
        rest_length: l_a00, its length with the electrodes short-circuited, m (part of the cable's rest
            length).
        stroke_min: the lower stroke limit, m.
        stroke_max: the upper stroke limit, m (above ``stroke_min``).
    """
    stiffness: float
    rest_length: float
    stroke_min: float
    stroke_max: float


@dataclass(frozen=True)
class Cable:
    """A cable between two nodes.

    The segment of rest length l0 has stiffness k_s / l0 and damping b_s / l0. Instead of the rest length,
    ``prestress`` may give the cable's tension at the model configuration: the rest length is then derived
    when the structure is built (eq. 9.30, zero stroke), and if both are given they must agree.

    Args:
        name: unique among all elements.
        nodes: its two end nodes (both fixed to the ground: a ground cable, which acts on no body).
        specific_stiffness: k_s (= EA), N.
        specific_damping: b_s, N s.
        rest_length: the whole active cable's rest length L0, m (piezo stack included); ``None`` means it
            is set later (commanded by a spool, or found by inverse statics) or follows from ``prestress``.
        prestress: the cable's tension at the model configuration, N.
        actuation: ``passive``, ``spool`` (commanded L0) or ``piezo`` (spool plus a piezo stack in series,
            see :class:`Piezo`).
        piezo: the stack of a piezo cable (required for, and only for, ``actuation="piezo"``).
        specific_mass: mass per length, kg/m, used only by the FEM (cables are massless in the multibody
            model).
        group: a free label (reports, placement).
    """
    name: str
    nodes: tuple[str, str]
    specific_stiffness: float
    specific_damping: float = 0.0
    rest_length: float | None = None
    prestress: float | None = None
    actuation: str = "passive"
    piezo: Piezo | None = None
    specific_mass: float = 0.0
    group: str = ""


@dataclass(frozen=True)
class Platform:
    """A rigid plate (hexagon: ``width`` across flats; triangle or disk: ``width`` = circumradius x 2).

    Its frame sits at the plate centroid with orientation ``rpy``.

    Args:
        name: unique among all elements.
        shape: ``hexagon``, ``triangle`` or ``disk`` (its inertia).
        width: m; hexagon: across flats; triangle, disk: twice the circumradius.
        thickness: the plate's thickness, m.
        density: kg/m^3; the mass is density x plate volume.
        position: the plate centre, world frame, at the model configuration, m.
        rpy: the plate's orientation (roll, pitch, yaw; R = Rz Ry Rx), rad.
        attachments: nodes fixed to the plate (joint points of struts, cable anchors).
    """
    name: str
    shape: str
    width: float
    thickness: float
    density: float
    position: Vector3
    rpy: Vector3 = (0.0, 0.0, 0.0)
    attachments: tuple[str, ...] = ()


@dataclass(frozen=True)
class Joint:
    """How a strut or platform hangs on its parent (or, in ``Tensegrity.loops``, a ball joint closing a
    loop between two bodies).

    The kinds and their coordinates are listed in the module's conventions.

    Args:
        name: unique among the joints.
        kind: ``weld``, ``ball``, ``universal``, ``revolute``, ``ball_on_line``, ``ball_on_plane`` or
            ``free``.
        child: the strut or platform that hangs on this joint.
        parent: the body it hangs on, or ``world``.
        node: the joint point, an end of a strut child (may be left out for ``free`` and ``weld``).
        frame_rpy: the joint frame's orientation relative to the parent body frame (roll, pitch, yaw), rad
            (universal: its first axis is the frame's x).
        axes: ``revolute``, ``ball_on_line``: the axis; ``ball_on_plane``: the plane's normal (one
            non-zero vector, parent frame).
        damping: viscous damping on the joint's coordinates, N m s/rad (N s/m for slides), >= 0.
    """
    name: str
    kind: str
    child: str
    parent: str = WORLD
    node: str | None = None
    frame_rpy: Vector3 = (0.0, 0.0, 0.0)
    axes: tuple[Vector3, ...] = ()
    damping: float = 0.0


# --------------------------------------------------------------------------------------------------
# The structure
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Tensegrity:
    """A tensegrity structure: plain, immutable data, validated when built (see :func:`validate`).

    Rest lengths given as ``prestress`` are resolved when it is built (eq. 9.30 at the model
    configuration).

    Args:
        name: the structure's name (reports, plots, the station's diagram).
        nodes: the points the elements join.
        struts: rigid bars between two nodes (compression members).
        cables: tension members between two nodes, numbered 1, 2, ... in the order given.
        platforms: rigid plates carrying nodes (attachments).
        joints: how every strut and platform hangs on its parent: a tree rooted at the world.
        loops: ball joints that close a loop between two bodies (a plate on several strut ends).
        gravity: gravity's acceleration, world frame, m/s^2.
        planar: a structure in the plane z = 0 (revolute and weld joints only).
        description: free text, shown by ``tensdrake info``.

    Raises:
        ModelError: the first rule the data break, naming the element.
    """
    name: str
    nodes: tuple[Node, ...]
    struts: tuple[Strut, ...]
    cables: tuple[Cable, ...]
    platforms: tuple[Platform, ...] = ()
    joints: tuple[Joint, ...] = ()
    loops: tuple[Joint, ...] = ()
    gravity: Vector3 = (0.0, 0.0, -9.80665)
    planar: bool = False
    description: str = ""

    def __post_init__(self):
        validate(self)
        _resolve_prestress(self)

    # -- lookups -------------------------------------------------------------------------------
    @property
    def node_names(self) -> list[str]:
        """The node names, in model order."""
        return [n.name for n in self.nodes]

    def node_index(self, name: str) -> int:
        """The 0-based index of a node.

        Args:
            name: the node's name.

        Returns:
            Its index in ``nodes``.

        Raises:
            KeyError: no node has that name.
        """
        return self._node_index()[name]

    def _node_index(self) -> dict[str, int]:
        return {n.name: i for i, n in enumerate(self.nodes)}

    def positions(self) -> np.ndarray:
        """Node positions at the model configuration.

        Returns:
            World coordinates, m, shape (n_nodes, 3), node order.
        """
        return np.array([n.position for n in self.nodes], dtype=float)

    def cable_node_indices(self) -> np.ndarray:
        """The node indices of the cable ends.

        Returns:
            0-based node indices, shape (n_cables, 2), cable order, each row in the cable's node order.
        """
        idx = self._node_index()
        return np.array([[idx[a], idx[b]] for a, b in (c.nodes for c in self.cables)], dtype=int)

    def strut_node_indices(self) -> np.ndarray:
        """The node indices of the strut ends.

        Returns:
            0-based node indices, shape (n_struts, 2), strut order, each row in the strut's node order.
        """
        idx = self._node_index()
        return np.array([[idx[a], idx[b]] for a, b in (s.nodes for s in self.struts)], dtype=int)

    def cable_lengths(self, positions: np.ndarray | None = None) -> np.ndarray:
        """The distances between the cable ends.

        Args:
            positions: node positions, m, shape (n_nodes, 3) (default: the model configuration).

        Returns:
            One length per cable, m, cable order.
        """
        x = self.positions() if positions is None else positions
        ij = self.cable_node_indices()
        return np.linalg.norm(x[ij[:, 1]] - x[ij[:, 0]], axis=1)

    def strut_length(self, strut: Strut) -> float:
        """A strut's length at the model configuration (its node distance).

        Args:
            strut: one of the structure's struts.

        Returns:
            The length, m.
        """
        x = self.positions()
        return float(np.linalg.norm(x[self.node_index(strut.nodes[1])] - x[self.node_index(strut.nodes[0])]))

    def strut_mass(self, strut: Strut) -> float:
        """A strut's mass: its ``mass``, else density x the solid cylinder's volume.

        Args:
            strut: one of the structure's struts.

        Returns:
            The mass, kg.
        """
        if strut.mass is not None:
            return strut.mass
        return strut.density * math.pi * strut.diameter ** 2 / 4.0 * self.strut_length(strut)

    @property
    def bodies(self) -> list[str]:
        """The rigid bodies' names: the struts, then the platforms."""
        return [s.name for s in self.struts] + [p.name for p in self.platforms]

    def body(self, name: str) -> Strut | Platform:
        """A rigid body by name.

        Args:
            name: a strut's or a platform's name.

        Returns:
            The strut or platform.

        Raises:
            KeyError: no body has that name.
        """
        for b in (*self.struts, *self.platforms):
            if b.name == name:
                return b
        raise KeyError(name)

    def joint_of(self, body: str) -> Joint:
        """The tree joint a body hangs on.

        Args:
            body: a strut's or a platform's name.

        Returns:
            The joint whose child it is.

        Raises:
            KeyError: no joint has that child.
        """
        for j in self.joints:
            if j.child == body:
                return j
        raise KeyError(body)

    @property
    def dof(self) -> int:
        """Coordinates of the joint tree (sum of the tree joints' coordinates): the plant's positions.

        With loops the physical degrees of freedom are fewer (see :meth:`counts`).
        """
        return sum(JOINT_DOF[j.kind] for j in self.joints)

    @property
    def mechanical_joints(self) -> list[Joint]:
        """Joints that are hardware: not a ``free`` body's placeholder, not a body welded to the ground;
        loop-closing joints included."""
        return [j for j in self.joints if j.kind != "free" and not (j.kind == "weld" and j.parent == WORLD)] \
            + list(self.loops)

    def counts(self) -> dict[str, int]:
        """Counts as a person states them (the manipulator has 6 universal joints; its base weld and
        the free top platform are boundary conditions, not joints).

        Returns:
            ``nodes``, ``struts``, ``cables``, ``platforms``, ``joints`` (the :attr:`mechanical_joints`),
            ``dof`` (physical: the tree's coordinates less 3 per loop-closing ball joint) and
            ``coordinates`` (the tree's).
        """
        return {"nodes": len(self.nodes), "struts": len(self.struts), "cables": len(self.cables),
                "platforms": len(self.platforms), "joints": len(self.mechanical_joints),
                "dof": self.dof - 3 * len(self.loops), "coordinates": self.dof}

    def node_carriers(self) -> list[str]:
        """For each node, the body it belongs to (the body that carries a cable force applied there).

        A node may lie on several bodies joined there (a strut end at a platform attachment, two
        struts sharing a ball joint); the force then passes through the joint, so any of them is
        right. The rule, for determinism: the first strut with that end, else the first platform
        listing it, else the world (a ground anchor).

        Returns:
            One body name (or ``world``) per node, node order.
        """
        carrier: dict[str, str] = {}
        for s in self.struts:
            for n in s.nodes:
                carrier.setdefault(n, s.name)
        for p in self.platforms:
            for n in p.attachments:
                carrier.setdefault(n, p.name)
        return [carrier.get(n.name, WORLD) for n in self.nodes]

    def with_rest_lengths(self, rest_lengths: Iterable[float]) -> "Tensegrity":
        """A copy with the cables' rest lengths replaced; prestress values are dropped.

        Args:
            rest_lengths: one rest length per cable, m, cable order.

        Returns:
            The new structure (validated again).

        Raises:
            ModelError: not one rest length per cable.
        """
        rl = [float(v) for v in rest_lengths]
        if len(rl) != len(self.cables):
            raise ModelError(f"{self.name}: {len(rl)} rest lengths given for {len(self.cables)} cables")
        return replace(self, cables=tuple(replace(c, rest_length=r, prestress=None) for c, r in zip(self.cables, rl)))

    def with_positions(self, positions: np.ndarray) -> "Tensegrity":
        """A copy at another configuration.

        Rest lengths stay; a prestress belonged to the old configuration and is dropped.

        Args:
            positions: node positions, m, shape (n_nodes, 3), node order.

        Returns:
            The new structure (validated again).
        """
        x = np.asarray(positions, dtype=float)
        return replace(self, nodes=tuple(replace(n, position=_vec3(p)) for n, p in zip(self.nodes, x)),
                       cables=tuple(replace(c, prestress=None) for c in self.cables))

    # -- (de)serialisation ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The structure as plain data (the structure file's mapping).

        Numbers become floats, tuples lists; optional fields at their defaults are left out so that
        hand-written files stay short (they are restored on load).

        Returns:
            A mapping that :meth:`from_dict` reads back.
        """
        return _to_plain(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "data") -> "Tensegrity":
        """A structure from plain data (a structure file's mapping, as YAML or JSON reads it).

        Args:
            data: the mapping (top-level keys as in :class:`Tensegrity`; elements as lists of mappings).
            source: what the messages call the data (e.g. the file name).

        Returns:
            The validated structure.

        Raises:
            ModelError: an unknown or missing key, or a value of the wrong type (naming the element, the
                key and, for numbers, the unit), or a broken rule.
        """
        return _from_plain(data, source)


# --------------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------------

def _finite(value, what: str):
    checks.finite(value, what, ModelError)


def _positive(value, what: str):
    checks.positive(value, what, ModelError)


def _vec3(v) -> Vector3:
    t = tuple(float(x) for x in v)
    if len(t) != 3:
        raise ModelError(f"expected 3 coordinates, got {len(t)}: {v!r}")
    return t


def validate(m: Tensegrity) -> None:
    """Check every rule of a structure.

    Args:
        m: the structure.

    Raises:
        ModelError: naming the first broken rule and its element.
    """

    name = m.name or "tensegrity"
    seen: set[str] = set()
    for n in m.nodes:
        if n.name in seen:
            raise ModelError(f"node {n.name!r}: duplicate node name")
        seen.add(n.name)
        if len(n.position) != 3:
            raise ModelError(f"node {n.name!r}: position must have 3 coordinates")
        _finite(n.position, f"node {n.name!r} position")
        if m.planar and abs(n.position[2]) > 0.0:
            raise ModelError(f"node {n.name!r}: a planar structure lies in z = 0 (got z = {n.position[2]})")
    if not m.nodes:
        raise ModelError(f"{name}: no nodes")
    _finite(m.gravity, f"{name} gravity")
    idx = m._node_index()
    x = m.positions()

    def check_nodes(kind: str, el_name: str, nodes) -> tuple[int, int]:
        if len(nodes) != 2:
            raise ModelError(f"{kind} {el_name!r}: must join exactly 2 nodes")
        for nd in nodes:
            if nd not in idx:
                raise ModelError(f"{kind} {el_name!r}: unknown node {nd!r}")
        a, b = idx[nodes[0]], idx[nodes[1]]
        if a == b:
            raise ModelError(f"{kind} {el_name!r}: joins node {nodes[0]!r} to itself")
        if np.linalg.norm(x[a] - x[b]) <= 1e-12:
            raise ModelError(f"{kind} {el_name!r}: zero length (nodes {nodes[0]!r} and {nodes[1]!r} coincide)")
        return a, b

    names: set[str] = set()
    pairs: dict[frozenset, str] = {}
    strut_pairs: set[frozenset] = set()
    for s in m.struts:
        if s.name in names:
            raise ModelError(f"strut {s.name!r}: duplicate element name")
        names.add(s.name)
        a, b = check_nodes("strut", s.name, s.nodes)
        key = frozenset((a, b))
        if key in pairs:
            raise ModelError(f"strut {s.name!r}: duplicates {pairs[key]!r} (same two nodes)")
        pairs[key] = f"strut {s.name}"
        strut_pairs.add(key)
        _positive(s.diameter, f"strut {s.name!r} diameter")
        if s.mass is None and s.density is None:
            raise ModelError(f"strut {s.name!r}: give a mass or a density")
        if s.mass is not None:
            _positive(s.mass, f"strut {s.name!r} mass")
        if s.density is not None:
            _positive(s.density, f"strut {s.name!r} density")
        if s.axial_stiffness is not None:
            _positive(s.axial_stiffness, f"strut {s.name!r} axial stiffness")
        if s.length is not None:
            _positive(s.length, f"strut {s.name!r} length")
            actual = float(np.linalg.norm(x[b] - x[a]))
            if abs(actual - s.length) > LENGTH_TOLERANCE * s.length:
                raise ModelError(f"strut {s.name!r}: declared length {s.length:.9g} m does not match its "
                                 f"node distance {actual:.9g} m")
    strut_ends = {}
    for s in m.struts:
        strut_ends.setdefault(frozenset((idx[s.nodes[0]], idx[s.nodes[1]])), s.name)

    for c in m.cables:
        if c.name in names:
            raise ModelError(f"cable {c.name!r}: duplicate element name")
        names.add(c.name)
        a, b = check_nodes("cable", c.name, c.nodes)
        key = frozenset((a, b))
        if key in strut_ends:
            raise ModelError(f"cable {c.name!r}: joins the two ends of strut {strut_ends[key]!r}")
        if key in pairs:
            raise ModelError(f"cable {c.name!r}: duplicates {pairs[key]!r} (same two nodes)")
        pairs[key] = f"cable {c.name}"
        _positive(c.specific_stiffness, f"cable {c.name!r} specific stiffness")
        _finite(c.specific_damping, f"cable {c.name!r} specific damping")
        if c.specific_damping < 0:
            raise ModelError(f"cable {c.name!r}: specific damping must be >= 0 (got {c.specific_damping})")
        _finite(c.specific_mass, f"cable {c.name!r} specific mass")
        if c.specific_mass < 0:
            raise ModelError(f"cable {c.name!r}: specific mass must be >= 0 (got {c.specific_mass})")
        if c.rest_length is not None:
            _positive(c.rest_length, f"cable {c.name!r} rest length")
        if c.prestress is not None:
            _finite(c.prestress, f"cable {c.name!r} prestress")
        if c.actuation not in ACTUATIONS:
            raise ModelError(f"cable {c.name!r}: actuation must be one of {ACTUATIONS} (got {c.actuation!r})")
        if c.actuation == "piezo":
            p = c.piezo
            if p is None:
                raise ModelError(f"cable {c.name!r}: piezo actuation needs piezo data (stiffness, rest length, stroke)")
            _positive(p.stiffness, f"cable {c.name!r} piezo stiffness")
            _positive(p.rest_length, f"cable {c.name!r} piezo rest length")
            _finite([p.stroke_min, p.stroke_max], f"cable {c.name!r} piezo stroke limits")
            if not p.stroke_min < p.stroke_max:
                raise ModelError(f"cable {c.name!r}: piezo stroke_min must be below stroke_max")
            if c.rest_length is not None and c.rest_length <= p.rest_length:
                raise ModelError(f"cable {c.name!r}: rest length {c.rest_length} m must exceed the piezo's "
                                 f"{p.rest_length} m (the passive segment would have no length)")
        elif c.piezo is not None:
            raise ModelError(f"cable {c.name!r}: has piezo data but actuation is {c.actuation!r}")

    for p in m.platforms:
        if p.name in names:
            raise ModelError(f"platform {p.name!r}: duplicate body name")
        names.add(p.name)
        if p.shape not in PLATFORM_SHAPES:
            raise ModelError(f"platform {p.name!r}: shape must be one of {PLATFORM_SHAPES} (got {p.shape!r})")
        _positive(p.width, f"platform {p.name!r} width")
        _positive(p.thickness, f"platform {p.name!r} thickness")
        _positive(p.density, f"platform {p.name!r} density")
        _finite(p.position, f"platform {p.name!r} position")
        _finite(p.rpy, f"platform {p.name!r} rpy")
        for nd in p.attachments:
            if nd not in idx:
                raise ModelError(f"platform {p.name!r}: unknown attachment node {nd!r}")

    _validate_joints(m, idx)


def _resolve_prestress(m: Tensegrity) -> None:
    """Derive rest lengths from prestress (eq. 9.30 at the model configuration), or check they agree."""
    if all(c.prestress is None for c in m.cables):
        return
    lengths = m.cable_lengths()
    cables = []
    for c, L in zip(m.cables, lengths):
        if c.prestress is not None:
            l_a00, c_a = (c.piezo.rest_length, 1.0 / c.piezo.stiffness) if c.piezo else (0.0, 0.0)
            if not c.prestress > -c.specific_stiffness:
                raise ModelError(f"cable {c.name!r}: prestress {c.prestress} N would need a negative rest length")
            L0 = float(rest_length_for_tension(c.prestress, L, c.specific_stiffness, l_a00, c_a))
            if not L0 > l_a00:
                raise ModelError(f"cable {c.name!r}: prestress {c.prestress} N needs rest length {L0:.6g} m, "
                                 f"not above the piezo's {l_a00} m")
            if c.rest_length is None:
                c = replace(c, rest_length=L0)
            elif abs(c.rest_length - L0) > 1e-9 * L0:
                raise ModelError(f"cable {c.name!r}: rest length {c.rest_length:.12g} m and prestress {c.prestress} N "
                                 f"disagree (that prestress needs {L0:.12g} m); give one of them")
        cables.append(c)
    object.__setattr__(m, "cables", tuple(cables))


def _validate_joints(m: Tensegrity, idx: dict[str, int]) -> None:
    bodies = {s.name: s for s in m.struts} | {p.name: p for p in m.platforms}
    parent_of: dict[str, str] = {}
    jnames: set[str] = set()
    for j in m.joints:
        if j.name in jnames:
            raise ModelError(f"joint {j.name!r}: duplicate joint name")
        jnames.add(j.name)
        if j.kind not in JOINT_KINDS:
            raise ModelError(f"joint {j.name!r}: kind must be one of {JOINT_KINDS} (got {j.kind!r})")
        if j.child not in bodies:
            raise ModelError(f"joint {j.name!r}: unknown child body {j.child!r}")
        if j.parent != WORLD and j.parent not in bodies:
            raise ModelError(f"joint {j.name!r}: unknown parent body {j.parent!r}")
        if j.parent == j.child:
            raise ModelError(f"joint {j.name!r}: joins body {j.child!r} to itself")
        if j.child in parent_of:
            raise ModelError(f"joint {j.name!r}: body {j.child!r} already has a parent joint "
                             f"(a body hangs on exactly one joint; close loops with cables)")
        parent_of[j.child] = j.parent
        _finite(j.frame_rpy, f"joint {j.name!r} frame_rpy")
        _finite(j.damping, f"joint {j.name!r} damping")
        if j.damping < 0:
            raise ModelError(f"joint {j.name!r}: damping must be >= 0")
        if j.kind not in ("free", "weld"):
            if j.node is None:
                raise ModelError(f"joint {j.name!r}: a {j.kind} joint needs its joint node")
        if j.node is not None:
            if j.node not in idx:
                raise ModelError(f"joint {j.name!r}: unknown node {j.node!r}")
            child = bodies[j.child]
            if isinstance(child, Strut) and j.node not in child.nodes:
                raise ModelError(f"joint {j.name!r}: node {j.node!r} is not an end of strut {j.child!r}")
            par = bodies.get(j.parent)
            if isinstance(par, Strut) and j.node not in par.nodes:
                raise ModelError(f"joint {j.name!r}: node {j.node!r} is not an end of parent strut {j.parent!r}")
            if isinstance(par, Platform) and j.node not in par.attachments:
                raise ModelError(f"joint {j.name!r}: node {j.node!r} is not an attachment of platform {j.parent!r}")
        need_axes = {"revolute": 1, "ball_on_line": 1, "ball_on_plane": 1}.get(j.kind, 0)
        if len(j.axes) != need_axes:
            raise ModelError(f"joint {j.name!r}: a {j.kind} joint takes {need_axes} axis vector(s), got {len(j.axes)}")
        for ax in j.axes:
            _finite(ax, f"joint {j.name!r} axis")
            if len(ax) != 3 or np.linalg.norm(ax) < 1e-12:
                raise ModelError(f"joint {j.name!r}: axis {ax!r} must be a non-zero 3-vector")
        if m.planar and j.kind not in ("weld", "revolute"):
            raise ModelError(f"joint {j.name!r}: a planar structure uses revolute or weld joints (got {j.kind})")

    for b in bodies:
        if b not in parent_of:
            what = "strut" if isinstance(bodies[b], Strut) else "platform"
            raise ModelError(f"{what} {b!r}: no support path (it is the child of no joint)")
    for j in m.loops:
        if j.name in jnames:
            raise ModelError(f"loop joint {j.name!r}: duplicate joint name")
        jnames.add(j.name)
        if j.kind != "ball":
            raise ModelError(f"loop joint {j.name!r}: loops close with ball joints only (got {j.kind!r})")
        for side in (j.child, j.parent):
            if side == WORLD:
                raise ModelError(f"loop joint {j.name!r}: a loop on the ground closes with a tree joint to the "
                                 f"world (a ball joint), not a loop joint")
            if side not in bodies:
                raise ModelError(f"loop joint {j.name!r}: unknown body {side!r}")
        if j.child == j.parent:
            raise ModelError(f"loop joint {j.name!r}: joins body {j.child!r} to itself")
        if j.node is None or j.node not in idx:
            raise ModelError(f"loop joint {j.name!r}: needs a known joint node (got {j.node!r})")
        for side in (j.child, j.parent):
            b = bodies[side]
            on = j.node in (b.nodes if isinstance(b, Strut) else b.attachments)
            if not on:
                raise ModelError(f"loop joint {j.name!r}: node {j.node!r} is not on body {side!r}")
        if j.axes or j.damping < 0:
            raise ModelError(f"loop joint {j.name!r}: a ball loop takes no axes and damping >= 0")
    for b in bodies:  # every chain of parents must end at the world, without a cycle
        chain, cur = [b], b
        while cur != WORLD:
            cur = parent_of[cur]
            if cur in chain:
                raise ModelError(f"body {b!r}: no support path (joint loop {' -> '.join(chain + [cur])})")
            chain.append(cur)


# --------------------------------------------------------------------------------------------------
# Plain-data conversion (YAML/JSON)
# --------------------------------------------------------------------------------------------------

def _plain_value(v):
    if isinstance(v, tuple):
        return [_plain_value(x) for x in v]
    if isinstance(v, (np.floating, np.integer)) or (isinstance(v, int) and not isinstance(v, bool)):
        return float(v)  # every number in a model is a real quantity
    if hasattr(v, "__dataclass_fields__"):
        return {f.name: _plain_value(getattr(v, f.name)) for f in fields(v)}
    return v


def _to_plain(m: Tensegrity) -> dict[str, Any]:
    d = _plain_value(m)
    # Drop empty optional fields so hand-written files stay short; defaults are restored on load.
    for key in ("struts", "cables", "platforms", "joints", "loops"):
        cls = {"struts": Strut, "cables": Cable, "platforms": Platform, "joints": Joint, "loops": Joint}[key]
        defaults = {f.name: f.default for f in fields(cls) if f.default is not _MISSING}
        for item in d[key]:
            for k in list(item):
                if k in defaults and _plain_value(defaults[k]) == item[k]:
                    del item[k]
    return d


# Units named in messages about a field of the wrong type (the fix is then obvious).
UNITS = {"position": "m", "diameter": "m", "density": "kg/m^3", "mass": "kg", "length": "m",
         "axial_stiffness": "N", "specific_stiffness": "N", "specific_damping": "N s", "rest_length": "m",
         "prestress": "N", "specific_mass": "kg/m", "width": "m", "thickness": "m", "stiffness": "N/m",
         "stroke_min": "m", "stroke_max": "m", "rpy": "rad", "frame_rpy": "rad", "gravity": "m/s^2"}


def _kind(v) -> str:
    return {bool: "a boolean", str: "a string", list: "a list", dict: "a mapping", type(None): "empty"}.get(
        type(v), f"a {type(v).__name__}")


def _number(v, what: str, key: str) -> float:
    """A real number from plain data: int or float, never a boolean (YAML's true would be 1 kg) or a string."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        unit = f" ({UNITS[key]})" if key in UNITS else ""
        hint = f": write {key}: {v[0]!r}" if isinstance(v, list) and len(v) == 1 and not isinstance(v[0], (list, dict)) \
            else (": remove the quotes" if isinstance(v, str) and _is_number(v) else "")
        raise ModelError(f"{what}: {key} must be a number{unit}, got {v!r} ({_kind(v)}){hint}")
    return float(v)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _vector(v, what: str, key: str) -> Vector3:
    unit = f" ({UNITS[key]})" if key in UNITS else ""
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ModelError(f"{what}: {key} must be a list of 3 numbers{unit}, e.g. [0, 0, 1]; got {v!r}")
    return tuple(_number(x, what, key) for x in v)


def _name(v, what: str, key: str) -> str:
    """A name or a keyword: YAML reads unquoted 7 as a number, which is still the name '7'."""
    if isinstance(v, bool) or isinstance(v, (list, dict)) or v is None:
        raise ModelError(f"{what}: {key} must be a name (text), got {v!r} ({_kind(v)})")
    return str(int(v)) if isinstance(v, float) and v.is_integer() else str(v)


def _names(v, what: str, key: str, count: int | None = None) -> tuple[str, ...]:
    if not isinstance(v, (list, tuple)) or (count is not None and len(v) != count):
        size = f"{count} " if count is not None else ""
        raise ModelError(f"{what}: {key} must be a list of {size}node names, got {v!r}")
    return tuple(_name(x, what, key) for x in v)


# How each field of the plain data is read: by the type it is declared with.
def _reader(annotation: str):
    optional = "None" in annotation
    base = annotation.replace("| None", "").strip()
    read = {"float": _number, "str": _name, "Vector3": _vector,
            "tuple[str, str]": lambda v, w, k: _names(v, w, k, 2),
            "tuple[str, ...]": _names,
            "tuple[Vector3, ...]": lambda v, w, k: tuple(_vector(a, w, k) for a in _list(v, w, k)),
            "Piezo": lambda v, w, k: _build(Piezo, v, f"{w} piezo")}[base]
    return (lambda v, w, k: None if v is None else read(v, w, k)) if optional else read


def _list(v, what: str, key: str) -> list:
    if v is None:
        return []
    if not isinstance(v, (list, tuple)):
        raise ModelError(f"{what}: {key} must be a list, got {v!r} ({_kind(v)})")
    return list(v)


def _build(cls, data: dict, where: str):
    if not isinstance(data, dict):
        raise ModelError(f"{where}: expected a mapping (key: value lines), got {data!r} ({_kind(data)})")
    known = {f.name: f for f in fields(cls)}
    unknown = set(data) - set(known)
    if unknown:
        raise ModelError(f"{where}: unknown field(s) {sorted(unknown)}; allowed: {sorted(known)}")
    missing = [f.name for f in known.values() if f.default is _MISSING and f.default_factory is _MISSING
               and f.name not in data]
    if missing:
        raise ModelError(f"{where}: missing field(s) {missing}")
    return cls(**{k: _reader(known[k].type)(v, where, k) for k, v in data.items()})


def _from_plain(data: dict[str, Any], source: str) -> Tensegrity:
    if not isinstance(data, dict):
        raise ModelError(f"{source}: a tensegrity file holds a mapping with nodes, struts, cables, ... "
                         f"(got {_kind(data)})")
    allowed = {f.name for f in fields(Tensegrity)}
    unknown = set(data) - allowed
    if unknown:
        raise ModelError(f"{source}: unknown top-level key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    for key in ("name", "nodes", "struts", "cables"):
        if key not in data:
            raise ModelError(f"{source}: missing top-level key {key!r}")
    nodes = tuple(_build(Node, nd, f"{source}: node #{i + 1}")
                  for i, nd in enumerate(_list(data["nodes"], source, "nodes (one mapping per node)")))
    parts = {}
    for key, cls, label in (("struts", Strut, "strut"), ("cables", Cable, "cable"),
                            ("platforms", Platform, "platform"), ("joints", Joint, "joint"),
                            ("loops", Joint, "loop joint")):
        items = _list(data.get(key), source, f"{key} (one mapping per {label})")
        parts[key] = tuple(_build(cls, it, f"{source}: {label} #{i + 1}"
                                  + (f" ({it.get('name')})" if isinstance(it, dict) and 'name' in it else ""))
                           for i, it in enumerate(items))
    gravity = _vector(data.get("gravity", (0.0, 0.0, -9.80665)), source, "gravity")
    planar = data.get("planar", False)
    if not isinstance(planar, bool):
        raise ModelError(f"{source}: planar must be true or false, got {planar!r} ({_kind(planar)})")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ModelError(f"{source}: description must be text, got {_kind(description)}")
    return Tensegrity(name=_name(data["name"], source, "name"), nodes=nodes, gravity=gravity, planar=planar,
                      description=description, **parts)
