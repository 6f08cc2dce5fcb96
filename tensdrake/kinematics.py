"""Forward kinematics of the joint tree in plain numpy: coordinates q -> body poses -> node positions.

The coordinates are those of :mod:`tensdrake.model` (and of the Drake plant built from the same model):
joints in model order, each joint's coordinates in its documented order. At the model configuration
``q = Kinematics.q0``; universal-joint angles there are the thesis's (e.g. +-30 deg at the manipulator's
home), other rotations start from the joint frame.

Everything is written with analytic functions only, so complex-step differentiation gives Jacobians
exact to machine precision (``node_jacobian``): statics and the FEM rely on that.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .inertia import platform_mass
from .model import JOINT_DOF, WORLD, Platform, Strut, Tensegrity

_H = 1e-30  # complex-step size


# --------------------------------------------------------------------------------------------------
# Rotations (complex-safe)
# --------------------------------------------------------------------------------------------------

def rot_x(a):
    """The rotation about the x axis by angle ``a``.

    Args:
        a: the angle, rad (may be complex, for complex-step derivatives).

    Returns:
        The 3 x 3 rotation matrix.
    """
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0 * a, 0 * a], [0 * a, c, -s], [0 * a, s, c]])


def rot_y(a):
    """The rotation about the y axis by angle ``a``.

    Args:
        a: the angle, rad (may be complex, for complex-step derivatives).

    Returns:
        The 3 x 3 rotation matrix.
    """
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0 * a, s], [0 * a, 1 + 0 * a, 0 * a], [-s, 0 * a, c]])


def rot_z(a):
    """The rotation about the z axis by angle ``a``.

    Args:
        a: the angle, rad (may be complex, for complex-step derivatives).

    Returns:
        The 3 x 3 rotation matrix.
    """
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0 * a], [s, c, 0 * a], [0 * a, 0 * a, 1 + 0 * a]])


def rpy_matrix(rpy):
    """Drake's RollPitchYaw: R = Rz(yaw) Ry(pitch) Rx(roll).

    Args:
        rpy: the angles (roll, pitch, yaw), rad (may be complex).

    Returns:
        The 3 x 3 rotation matrix.
    """
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def matrix_rpy(R) -> np.ndarray:
    """Inverse of :func:`rpy_matrix` (pitch in [-pi/2, pi/2]); real matrices only.

    Args:
        R: a 3 x 3 rotation matrix (a complex one is read by its real part).

    Returns:
        The angles (roll, pitch, yaw), rad.
    """
    R = np.real(R)
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def axis_angle(axis, a):
    """Rodrigues' formula: the rotation by ``a`` about ``axis``.

    Args:
        axis: the rotation axis (3 components, normalised here).
        a: the angle, rad.

    Returns:
        The 3 x 3 rotation matrix.
    """
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


def z_to(direction) -> np.ndarray:
    """The smallest rotation that takes the z axis to ``direction``.

    Args:
        direction: the target direction (3 components, normalised here).

    Returns:
        The 3 x 3 rotation matrix (a half turn about x when ``direction`` is -z).
    """
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    s, c = np.linalg.norm(v), float(z @ d)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return axis_angle(v / s, np.arctan2(s, c))


def plane_axes(normal) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangent axes (t1, t2) of the plane with this normal, t1 x t2 = n.

    Args:
        normal: the plane's normal (3 components, normalised here).

    Returns:
        The two tangent unit vectors ``(t1, t2)``.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    e = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = e - (e @ n) * n
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def universal_angles(direction_in_frame) -> tuple[float, float]:
    """Angles (a, b) with Rx(a) Ry(b) z = d: the universal joint that points a strut along d.

    Args:
        direction_in_frame: d, the strut's direction in the joint frame (normalised here).

    Returns:
        The joint angles ``(a, b)``, rad.
    """
    d = np.asarray(direction_in_frame, dtype=float)
    d = d / np.linalg.norm(d)
    b = np.arcsin(np.clip(d[0], -1.0, 1.0))
    a = np.arctan2(-d[1], d[2])
    return float(a), float(b)


# --------------------------------------------------------------------------------------------------
# The tree
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class JointFrames:
    """Where a joint sits, as the Drake plant builds it too: frame F on the parent (R_PF, p_PF), the
    joint's moving frame M, and the constant offsets from M to the child frame.

    Args:
        kind: the joint kind (see :data:`tensdrake.model.JOINT_DOF`).
        child: the child body's index in ``Kinematics.body_names``.
        parent: the parent body's index, -1 for the world.
        q_slice: the joint's coordinates within q.
        R_PF: the joint frame's rotation in the parent frame.
        p_PF: the joint point in the parent frame, m.
        r_child: the child origin relative to the joint point, child frame, m.
        R_off: the constant rotation from the joint's moving frame to the child frame.
        axes: unit hinge or slide axes in the joint frame (``ball_on_plane``: the plane's two tangents).
    """
    kind: str
    child: int           # body index
    parent: int          # body index, -1 for the world
    q_slice: slice
    R_PF: np.ndarray     # joint frame in parent frame
    p_PF: np.ndarray     # joint point in parent frame
    r_child: np.ndarray  # child origin relative to the joint point, in child frame
    R_off: np.ndarray    # constant rotation from the joint's moving frame to the child frame
    axes: tuple          # hinge or slide axes in the joint frame (ball_on_plane: the plane's two tangents)


class Kinematics:
    """Forward kinematics of a :class:`Tensegrity`'s joint tree.

    Attributes ``q0`` (the coordinates of the model configuration), ``nq``, ``body_names`` (model
    order) and ``joint_frames`` (joint name -> :class:`JointFrames`) describe the tree.

    Args:
        model: the structure.
    """

    def __init__(self, model: Tensegrity):
        self.model = model
        self.body_names = model.bodies
        bidx = {b: i for i, b in enumerate(self.body_names)}
        x0 = model.positions()
        nidx = model._node_index()
        self.body_R0, self.body_p0 = self._model_body_poses(model, x0, nidx)
        # joints in an order where parents come first
        order, placed = [], {WORLD}
        pending = list(model.joints)
        while pending:
            for j in list(pending):
                if j.parent in placed:
                    order.append(j)
                    placed.add(j.child)
                    pending.remove(j)
        self._model_order = list(model.joints)
        starts, k = {}, 0
        for j in model.joints:
            starts[j.name] = k
            k += JOINT_DOF[j.kind]
        self.nq = k
        q0 = np.zeros(k)
        self._joints: list[JointFrames] = []
        for j in order:
            c = bidx[j.child]
            par = bidx.get(j.parent, -1)
            R_P = np.eye(3) if par < 0 else self.body_R0[par]
            p_P = np.zeros(3) if par < 0 else self.body_p0[par]
            if j.kind == "free":
                R_PF, x_joint = np.eye(3), self.body_p0[c]
            else:
                R_PF = rpy_matrix(j.frame_rpy)
                x_joint = x0[nidx[j.node]] if j.node is not None else self.body_p0[c]
            p_PF = R_P.T @ (x_joint - p_P)
            R_WF = R_P @ R_PF
            R_C = self.body_R0[c]
            sl = slice(starts[j.name], starts[j.name] + JOINT_DOF[j.kind])
            axes = tuple(R_WF.T @ (np.asarray(a, float) / np.linalg.norm(a)) for a in j.axes)
            R_FM = R_WF.T @ R_C  # what the joint rotation must produce at the model configuration
            if j.kind == "universal":
                a, b = universal_angles(R_FM[:, 2])
                q0[sl] = (a, b)
                R_off = (rot_x(a) @ rot_y(b)).T @ R_FM
            elif j.kind in ("ball", "ball_on_line", "ball_on_plane"):
                rpy = matrix_rpy(R_FM)
                q0[sl.stop - 3:sl.stop] = rpy
                R_off = rpy_matrix(rpy).T @ R_FM
            elif j.kind == "free":
                rpy = matrix_rpy(R_C)
                q0[sl] = np.concatenate([rpy, self.body_p0[c]])
                R_off = rpy_matrix(rpy).T @ R_C
                p_PF = np.zeros(3)
            else:  # weld, revolute
                R_off = R_FM
            if j.kind == "ball_on_plane":
                axes = plane_axes(axes[0])
            r_child = R_C.T @ (self.body_p0[c] - x_joint)
            self._joints.append(JointFrames(j.kind, c, par, sl, R_PF, p_PF, r_child, R_off, axes))
        self.q0 = q0
        self.joint_frames: dict[str, JointFrames] = {j.name: jd for j, jd in zip(order, self._joints)}
        # nodes on bodies
        carriers = model.node_carriers()
        self.node_body = np.array([bidx.get(b, -1) for b in carriers])
        self.node_local = np.array([x0[i] if b < 0 else self.body_R0[b].T @ (x0[i] - self.body_p0[b])
                                    for i, b in enumerate(self.node_body)])
        self.body_mass = np.array([self._mass(model, model.body(b)) for b in self.body_names])

    # -- model configuration ------------------------------------------------------------------
    @staticmethod
    def _model_body_poses(model: Tensegrity, x0, nidx):
        Rs, ps = [], []
        joint_of = {j.child: j for j in model.joints}
        R_of: dict[str, np.ndarray] = {}

        def body_R(name: str) -> np.ndarray:
            if name == WORLD:
                return np.eye(3)
            if name in R_of:
                return R_of[name]
            b = model.body(name)
            if isinstance(b, Platform):
                R = rpy_matrix(b.rpy)
            else:
                d = x0[nidx[b.nodes[1]]] - x0[nidx[b.nodes[0]]]
                j = joint_of[name]
                if j.kind == "universal":
                    R_WF = body_R(j.parent) @ rpy_matrix(j.frame_rpy)
                    a, bb = universal_angles(R_WF.T @ d)
                    R = R_WF @ rot_x(a) @ rot_y(bb)
                else:
                    R = z_to(d)
            R_of[name] = R
            return R

        for name in model.bodies:
            b = model.body(name)
            Rs.append(body_R(name))
            if isinstance(b, Platform):
                ps.append(np.asarray(b.position, float))
            else:
                ps.append(0.5 * (x0[nidx[b.nodes[0]]] + x0[nidx[b.nodes[1]]]))
        return np.array(Rs), np.array(ps)

    @staticmethod
    def _mass(model: Tensegrity, b) -> float:
        if isinstance(b, Strut):
            return model.strut_mass(b)
        return platform_mass(b)

    # -- forward kinematics -------------------------------------------------------------------
    def body_poses(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The body frames' poses at coordinates q. Complex-safe.

        Args:
            q: the generalised coordinates, shape (nq,) (rad and m, see :attr:`q_units`).

        Returns:
            Rotations, shape (n_bodies, 3, 3), and origins, shape (n_bodies, 3), m, world frame, bodies in
            ``body_names`` order.
        """
        q = np.asarray(q)
        dt = np.result_type(q.dtype, float)
        nb = len(self.body_names)
        R = np.zeros((nb, 3, 3), dtype=dt)
        p = np.zeros((nb, 3), dtype=dt)
        for jd in self._joints:
            if jd.parent < 0:
                R_P, p_P = np.eye(3), np.zeros(3)
            else:
                R_P, p_P = R[jd.parent], p[jd.parent]
            R_WF = R_P @ jd.R_PF
            x_joint = p_P + R_P @ jd.p_PF
            qj = q[jd.q_slice]
            k = jd.kind
            if k == "weld":
                R_FM = np.eye(3)
            elif k == "revolute":
                R_FM = axis_angle_c(jd.axes[0], qj[0])
            elif k == "universal":
                R_FM = rot_x(qj[0]) @ rot_y(qj[1])
            elif k == "ball":
                R_FM = rpy_matrix(qj)
            elif k == "ball_on_line":
                x_joint = x_joint + R_WF @ (jd.axes[0] * qj[0])
                R_FM = rpy_matrix(qj[1:4])
            elif k == "ball_on_plane":
                x_joint = x_joint + R_WF @ (jd.axes[0] * qj[0] + jd.axes[1] * qj[1])
                R_FM = rpy_matrix(qj[2:5])
            elif k == "free":
                R_FM = rpy_matrix(qj[0:3])
                x_joint = qj[3:6] + 0 * x_joint
            R_C = R_WF @ R_FM @ jd.R_off
            R[jd.child] = R_C
            p[jd.child] = x_joint + R_C @ jd.r_child
        return R, p

    def node_positions(self, q) -> np.ndarray:
        """The node positions at coordinates q. Complex-safe.

        Args:
            q: the generalised coordinates, shape (nq,).

        Returns:
            Positions, shape (n_nodes, 3), m, world frame, nodes in model order.
        """
        R, p = self.body_poses(q)
        dt = R.dtype
        x = np.empty((len(self.node_body), 3), dtype=dt)
        for i, (b, r) in enumerate(zip(self.node_body, self.node_local)):
            x[i] = r if b < 0 else p[b] + R[b] @ r
        return x

    def cable_lengths(self, q) -> np.ndarray:
        """The cables' lengths (node to node) at coordinates q. Complex-safe.

        Args:
            q: the generalised coordinates, shape (nq,).

        Returns:
            Lengths, shape (n_cables,), m, cables in model order.
        """
        x = self.node_positions(q)
        ij = self.model.cable_node_indices()
        d = x[ij[:, 1]] - x[ij[:, 0]]
        return np.sqrt(np.sum(d * d, axis=1))

    # -- Jacobians (complex step) ----------------------------------------------------------------
    def _jacobian(self, f, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        cols = []
        for k in range(self.nq):
            dq = q.astype(complex)
            dq[k] += 1j * _H
            cols.append(np.imag(f(dq)).ravel() / _H)
        return np.array(cols).T

    def node_jacobian(self, q) -> np.ndarray:
        """d(node positions, flattened n_nodes x 3)/dq, by complex step.

        Args:
            q: the generalised coordinates, shape (nq,).

        Returns:
            The Jacobian, shape (3 n_nodes, nq).
        """
        return self._jacobian(self.node_positions, q)

    def cable_jacobian(self, q) -> np.ndarray:
        """dL/dq, by complex step: row i is the length rate of cable i per unit coordinate rate.

        Args:
            q: the generalised coordinates, shape (nq,).

        Returns:
            The Jacobian, shape (n_cables, nq).
        """
        return self._jacobian(self.cable_lengths, q)

    def com_jacobian(self, q) -> np.ndarray:
        """d(body origins = centres of mass, flattened n_bodies x 3)/dq, by complex step.

        Args:
            q: the generalised coordinates, shape (nq,).

        Returns:
            The Jacobian, shape (3 n_bodies, nq).
        """
        return self._jacobian(lambda qq: self.body_poses(qq)[1], q)

    def gravity_force(self, q) -> np.ndarray:
        """Generalised gravity force Q_g = sum_b m_b J_b^T g (the body frames sit at the centres of mass).

        Args:
            q: the generalised coordinates, shape (nq,).

        Returns:
            Q_g, shape (nq,): N for translations, N m for angles.
        """
        g = np.asarray(self.model.gravity, float)
        Jc = self.com_jacobian(q).reshape(len(self.body_names), 3, self.nq)
        return np.einsum("b,bjk,j->k", self.body_mass, Jc, g)

    @cached_property
    def q_names(self) -> list[str]:
        """``joint.coordinate`` of each generalised coordinate, model order (e.g. ``top.roll``, ``U1.x``)."""
        return [f"{j.name}.{lab}" for j in self._model_order for lab, _ in _COORDINATES[j.kind]]

    @cached_property
    def q_units(self) -> list[str]:
        """The unit of each coordinate of :attr:`q_names`: ``rad`` (angles) or ``m`` (translations)."""
        return [unit for j in self._model_order for _, unit in _COORDINATES[j.kind]]

    @cached_property
    def v_names(self) -> list[str]:
        """``joint.velocity`` of each of Drake's generalised velocities, model order: the angular velocity
        ``wx wy wz`` of a ball or free joint (not the rate of its roll-pitch-yaw angles), ``vx vy vz`` the
        free joint's translational velocity, ``<coordinate>_dot`` the rate of any other coordinate."""
        return [f"{j.name}.{lab}" for j in self._model_order for lab, _ in _VELOCITIES[j.kind]]

    @cached_property
    def v_units(self) -> list[str]:
        """The unit of each velocity of :attr:`v_names`: ``rad/s`` or ``m/s``."""
        return [unit for j in self._model_order for _, unit in _VELOCITIES[j.kind]]


# (name, unit) of each joint kind's coordinates and Drake generalised velocities, in Drake's order
_ANGLES = [("roll", "rad"), ("pitch", "rad"), ("yaw", "rad")]
_SPIN = [("wx", "rad/s"), ("wy", "rad/s"), ("wz", "rad/s")]
_COORDINATES = {"weld": [], "ball": _ANGLES, "universal": [("x", "rad"), ("y", "rad")], "revolute": [("angle", "rad")],
                "ball_on_line": [("slide", "m"), *_ANGLES], "ball_on_plane": [("slide_u", "m"), ("slide_v", "m"), *_ANGLES],
                "free": [*_ANGLES, ("x", "m"), ("y", "m"), ("z", "m")]}
_VELOCITIES = {"weld": [], "ball": _SPIN, "universal": [("x_dot", "rad/s"), ("y_dot", "rad/s")],
               "revolute": [("angle_dot", "rad/s")], "ball_on_line": [("slide_dot", "m/s"), *_SPIN],
               "ball_on_plane": [("slide_u_dot", "m/s"), ("slide_v_dot", "m/s"), *_SPIN],
               "free": [*_SPIN, ("vx", "m/s"), ("vy", "m/s"), ("vz", "m/s")]}


def axis_angle_c(axis, a):
    """Rodrigues' formula with a possibly complex angle (axis real).

    Args:
        axis: the unit rotation axis (3 real components, not normalised here).
        a: the angle, rad (may be complex).

    Returns:
        The 3 x 3 rotation matrix.
    """
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)
