"""Cable forces in generalised coordinates: joint-tree kinematics from the state vector, the appendix-B
force law, and the generalised forces J^T t, written twice with the same equations.

* :func:`generic_cable_state`: numpy on float or object (Drake AutoDiffXd) arrays, calling
  :func:`tensdrake.cable_law.tension`; what ``Linearize`` and ``FirstOrderTaylorApproximation`` run.
* :func:`cable_kernel`: the same arithmetic as one numba-compiled loop over joints and cables, on the
  state and the two flat arrays of a :class:`CableWorkspace` (numba checks the type of every argument
  on every call, ~0.2 us each: three arguments instead of twenty). The loop carries a transcription of
  ``cable_law.tension`` (a numba-cached kernel cannot call into another module: its cache would not
  notice that module changing); tests hold it equal to the law bit for bit.
* :func:`cable_jacobian`: after a :func:`cable_kernel` call, the cable length Jacobian dL/dv from the
  same workspace (the computed-torque controller's J_v; a test holds it equal to Drake's point
  Jacobians).
* :func:`rest_lengths_for_moving_tension`: :func:`tensdrake.cable_law.rest_length_for_moving_tension`
  compiled (the controller inverts the law at every sample; a test holds it equal bit for bit).

The tree (:class:`JointTree`) is a list of joints, parents before children, each joining frame F, fixed
on the parent body, to frame M, fixed on the child body, with the coordinates of Drake's joints of the
same kind (so the state vector of a MultibodyPlant is read as it is; ``tensdrake.systems.cables.joint_tree``
reads the tables off a plant):

======================  ===========================  ==========================================
kind                    q                            v
======================  ===========================  ==========================================
``weld``                none                         none
``revolute``            angle about ``axis`` (F)     its rate
``prismatic``           slide along ``axis`` (F)     its rate
``universal``           R_FM = Rx(q0) Ry(q1)         q rates
``ball_rpy``            R_FM = Rz(y) Ry(p) Rx(r)     w_FM in F
``rpy_floating``        [rpy, p_FM in F]             [w_FM in F, v_FM in F]
``quaternion_floating`` [w, x, y, z, p_FM in F]      [w_FM in F, v_FM in F]
======================  ===========================  ==========================================

Body 0 is the world. Poses and velocities are in the world frame; body spatial forces are [torque about
the body origin, force], Drake's order. The generalised force of joint coordinate k is the power of the
wrench on the child's subtree per unit v_k (J^T t): a_k . tau_Mo + l_k . f with a_k, l_k the angular and
linear velocity of M per unit v_k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import cable_law

try:  # numba is a dependency, but keep the module importable (and correct) without it
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None

JOINT_KINDS = ("weld", "revolute", "prismatic", "universal", "ball_rpy", "rpy_floating", "quaternion_floating")
WELD, REVOLUTE, PRISMATIC, UNIVERSAL, BALL_RPY, RPY_FLOATING, QUATERNION_FLOATING = range(len(JOINT_KINDS))
JOINT_NQ = (0, 1, 1, 2, 3, 6, 7)
JOINT_NV = (0, 1, 1, 2, 3, 6, 6)


@dataclass(frozen=True)
class JointTree:
    """Joints in an order where every parent body comes before its children (validated).

    ``kind`` codes index :data:`JOINT_KINDS`; ``parent`` / ``child`` are body numbers (0 = world);
    ``q_start`` / ``v_start`` locate the joint's coordinates in the state's q and v parts; ``X_PF``
    (nj, 3, 4) is [R | p] of F in the parent's frame, ``X_MC`` (nj, 3, 4) that of the child's frame in M;
    ``axis`` (nj, 3) the unit revolute or prismatic axis in F (unused otherwise).
    """
    kind: np.ndarray
    parent: np.ndarray
    child: np.ndarray
    q_start: np.ndarray
    v_start: np.ndarray
    X_PF: np.ndarray
    X_MC: np.ndarray
    axis: np.ndarray
    num_bodies: int
    num_positions: int
    num_velocities: int

    def __post_init__(self):
        ints = {k: np.array(getattr(self, k), dtype=np.int64).reshape(-1)
                for k in ("kind", "parent", "child", "q_start", "v_start")}
        nj = len(ints["kind"])
        reals = {"X_PF": (nj, 3, 4), "X_MC": (nj, 3, 4), "axis": (nj, 3)}
        for k, shape in reals.items():
            a = np.ascontiguousarray(np.array(getattr(self, k), dtype=float).reshape(shape))
            if not np.all(np.isfinite(a)):
                raise ValueError(f"JointTree: {k} must be finite")
            object.__setattr__(self, k, a)
        for k, a in ints.items():
            if a.shape != (nj,):
                raise ValueError(f"JointTree: {k} has {a.size} entries for {nj} joints")
            object.__setattr__(self, k, a)
        nb = int(self.num_bodies)
        object.__setattr__(self, "num_bodies", nb)
        placed = {0}
        for j in range(nj):
            kind, par, ch = int(self.kind[j]), int(self.parent[j]), int(self.child[j])
            if not 0 <= kind < len(JOINT_KINDS):
                raise ValueError(f"JointTree: joint {j} has unknown kind code {kind}")
            if par not in placed:
                raise ValueError(f"JointTree: joint {j}'s parent body {par} is not placed by an earlier joint")
            if not 0 < ch < nb or ch in placed:
                raise ValueError(f"JointTree: joint {j}'s child body {ch} is the world, out of range or placed twice")
            placed.add(ch)
            for what, start, count, size in (("q", self.q_start[j], JOINT_NQ[kind], self.num_positions),
                                             ("v", self.v_start[j], JOINT_NV[kind], self.num_velocities)):
                if count and not 0 <= start <= size - count:
                    raise ValueError(f"JointTree: joint {j}'s {what} coordinates {start}..{start + count - 1} "
                                     f"lie outside 0..{size - 1}")
        if len(placed) != nb:
            raise ValueError(f"JointTree: bodies {sorted(set(range(nb)) - placed)} are placed by no joint")


# --------------------------------------------------------------------------------------------------
# The generic path (float or AutoDiffXd arrays)
# --------------------------------------------------------------------------------------------------

def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _cross_rows(a, b):
    """Row-wise cross product of (n, 3) arrays; plain arithmetic, so object (AutoDiffXd) arrays work."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                     a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _joint_motion(kind, axis, q, v):
    """(R_FM, p_FM, w_FM_F, v_FM_F) of one joint from its own q and v (generic scalars)."""
    zero = np.zeros(3) * q[0] if len(q) else np.zeros(3)
    if kind == WELD:
        return np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3)
    if kind == REVOLUTE:
        K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        R = np.eye(3) + np.sin(q[0]) * K + (1.0 - np.cos(q[0])) * (K @ K)
        return R, zero, axis * v[0], zero
    if kind == PRISMATIC:
        return np.eye(3), axis * q[0], zero, axis * v[0]
    if kind == UNIVERSAL:
        ca, sa, cb, sb = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
        R = np.array([[cb, 0.0 * ca, sb], [sa * sb, ca, -sa * cb], [-ca * sb, sa, ca * cb]])
        return R, zero, np.array([v[0], 0.0 * v[1], 0.0 * v[1]]) + v[1] * np.array([0.0 * ca, ca, sa]), zero
    if kind in (BALL_RPY, RPY_FLOATING):
        R = _rpy(q[0], q[1], q[2])
        if kind == BALL_RPY:
            return R, zero, np.array(v[0:3]), zero
        return R, np.array(q[3:6]), np.array(v[0:3]), np.array(v[3:6])
    w, x, y, z = q[0], q[1], q[2], q[3]  # QUATERNION_FLOATING: Drake normalises the quaternion
    s = 2.0 / (w * w + x * x + y * y + z * z)
    R = np.array([[1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
                  [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
                  [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)]])
    return R, np.array(q[4:7]), np.array(v[0:3]), np.array(v[3:6])


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def tree_motion(tree: JointTree, x):
    """Body rotations R (nb, 3, 3), origins p (nb, 3), angular velocities w (nb, 3) and origin
    velocities v (nb, 3) in world, from the state x = [q, v]; plus each joint's R_WF and M origin
    (what :func:`tree_generalized_forces` needs). Generic: float or object arrays."""
    x = np.asarray(x)
    nq, nb = tree.num_positions, tree.num_bodies
    q, v = x[:nq], x[nq:]
    dtype = x.dtype if x.dtype == object else float
    R = np.zeros((nb, 3, 3), dtype=dtype)
    R[0] = np.eye(3)
    p, w, vel = (np.zeros((nb, 3), dtype=dtype) for _ in range(3))
    RWF, pM = [], []
    for j in range(len(tree.kind)):
        kind, P, C = int(tree.kind[j]), int(tree.parent[j]), int(tree.child[j])
        qs, vs = int(tree.q_start[j]), int(tree.v_start[j])
        R_FM, p_FM, w_FM, v_FM = _joint_motion(kind, tree.axis[j], q[qs:qs + JOINT_NQ[kind]],
                                               v[vs:vs + JOINT_NV[kind]])
        R_WF = R[P] @ tree.X_PF[j, :, :3]
        p_F = p[P] + R[P] @ tree.X_PF[j, :, 3]
        R_WM = R_WF @ R_FM
        p_M = p_F + R_WF @ p_FM
        R[C] = R_WM @ tree.X_MC[j, :, :3]
        p[C] = p_M + R_WM @ tree.X_MC[j, :, 3]
        w_rel = R_WF @ w_FM
        w[C] = w[P] + w_rel
        vel[C] = vel[P] + _cross(w[P], p[C] - p[P]) + R_WF @ v_FM + _cross(w_rel, p[C] - p_M)
        RWF.append(R_WF)
        pM.append(p_M)
    return R, p, w, vel, RWF, pM


def tree_generalized_forces(tree: JointTree, x, p, RWF, pM, F):
    """Generalised forces (nv) of the body spatial forces F (nb, 6; [torque about the body origin,
    force], world), from :func:`tree_motion`'s p, R_WF and M origins. Generic."""
    q = np.asarray(x)[:tree.num_positions]
    acc = np.array(F, copy=True)
    dtype = acc.dtype
    tau = np.zeros(tree.num_velocities, dtype=dtype)
    for j in reversed(range(len(tree.kind))):
        kind, P, C = int(tree.kind[j]), int(tree.parent[j]), int(tree.child[j])
        vs = int(tree.v_start[j])
        t_C, f = acc[C, :3], acc[C, 3:]
        t_M = t_C + _cross(p[C] - pM[j], f)  # moment about the joint's M origin
        R_WF = RWF[j]
        if kind in (REVOLUTE, PRISMATIC):
            a = R_WF @ tree.axis[j]
            tau[vs] = a @ (t_M if kind == REVOLUTE else f)
        elif kind == UNIVERSAL:
            qa = q[int(tree.q_start[j])]
            tau[vs] = R_WF[:, 0] @ t_M
            tau[vs + 1] = (np.cos(qa) * R_WF[:, 1] + np.sin(qa) * R_WF[:, 2]) @ t_M
        elif kind == BALL_RPY:
            tau[vs:vs + 3] = R_WF.T @ t_M
        elif kind in (RPY_FLOATING, QUATERNION_FLOATING):
            tau[vs:vs + 3] = R_WF.T @ t_M
            tau[vs + 3:vs + 6] = R_WF.T @ f
        acc[P, :3] = acc[P, :3] + t_C + _cross(p[C] - p[P], f)
        acc[P, 3:] = acc[P, 3:] + f
    return tau


def generic_cable_state(tree: JointTree, body_a, p_a, body_b, p_b, params, x, L0, delta, delta_dot,
                        bilateral: bool):
    """(tau, tension, length, length rate, F): generalised forces (nv), the cables' tensions, lengths
    and rates (n), and the body spatial forces F (nb, 6; world row 0 included) at state x.

    ``params`` = (k_s, b_s, l_a00, c_a) per cable (:func:`tensdrake.cable_law.cable_parameters`).
    Float or object arrays.
    """
    R, p, w, vel, RWF, pM = tree_motion(tree, x)
    ends = []
    for body, pt in ((body_a, p_a), (body_b, p_b)):
        Rb = R[body]
        arm = Rb[:, :, 0] * pt[:, 0:1] + Rb[:, :, 1] * pt[:, 1:2] + Rb[:, :, 2] * pt[:, 2:3]
        ends.append((p[body] + arm, vel[body] + _cross_rows(w[body], arm), arm))
    (pa, va, arm_a), (pb, vb, arm_b) = ends
    d = pb - pa
    length = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    # Coincident ends (L = 0, e.g. all bodies at the origin of a default context) have no direction:
    # u = 0, so no force and no rate; such a cable is slack anyway (L < L0).
    u = d / np.where(length > 0.0, length, 1.0)[:, None]
    dv = vb - va
    rate = u[:, 0] * dv[:, 0] + u[:, 1] * dv[:, 1] + u[:, 2] * dv[:, 2]
    k_s, b_s, l_a00, c_a = params
    T = cable_law.tension(length, rate, L0, delta, delta_dot, k_s, b_s, l_a00, c_a, bilateral=bilateral)
    f_a = T[:, None] * u  # tension pulls end a towards b, end b towards a
    S_a, S_b = (np.eye(tree.num_bodies)[:, np.asarray(b)] for b in (body_a, body_b))  # incidence (nb, n)
    F = (S_a @ np.concatenate([_cross_rows(arm_a, f_a), f_a], axis=1)
         - S_b @ np.concatenate([_cross_rows(arm_b, f_a), f_a], axis=1))
    tau = tree_generalized_forces(tree, x, p, RWF, pM, F)
    return tau, T, length, rate, F


# --------------------------------------------------------------------------------------------------
# The compiled path
# --------------------------------------------------------------------------------------------------

# The kernel's data: an int64 array (a header of counts and block offsets, then the joint and cable
# tables) and a float64 array of blocks, each (rows, width) row-major:
#   joint_consts  (nj, 27)  X_PF [R | p] row-major 3x4 (0:12), X_MC likewise (12:24), axis (24:27)
#   joint_scratch (nj, 14)  R_WF row-major (0:9), M origin (9:12), universal cos q0, sin q0 (12:14)
#   cable_consts  (n, 10)   end a in its body (0:3), end b (3:6), k_s, b_s, l_a00, c_a (6:10)
#   commands      (n, 3)    L0, delta, delta_dot
#   bodies        (nb, 18)  R row-major (0:9), origin (9:12), angular velocity (12:15), origin velocity (15:18)
#   wrenches      (nb, 12)  cable wrench [torque about origin, force] (0:6), subtree accumulator (6:12)
#   out           (nv + 3n) generalised forces, tensions, lengths, length rates
_H_NJ, _H_NB, _H_N, _H_NQ, _H_NV, _H_BILATERAL = range(6)
_INT_BLOCKS = {"joints": 5, "cables": 2}
_REAL_BLOCKS = {"joint_consts": 27, "joint_scratch": 14, "cable_consts": 10, "commands": 3, "bodies": 18,
                "wrenches": 12, "out": 1}
_HEADER = 6 + len(_INT_BLOCKS) + len(_REAL_BLOCKS)
(_O_JOINTS, _O_CABLES, _O_JC, _O_JS, _O_CC, _O_CMD, _O_BODIES, _O_WRENCH, _O_OUT) = range(6, _HEADER)


class CableWorkspace:
    """The tables and buffers of :func:`cable_kernel`: ``ints`` (read-only) and ``reals``.

    Numpy views into ``reals``: ``commands`` (n, 3) = [L0, delta, delta_dot] to write before a call,
    ``out`` (nv + 3n), ``wrenches`` (nb, 12; the body spatial forces are columns 0:6) to read after.
    ``copy()`` (also ``copy.deepcopy``) gives an independent workspace sharing the tables: one per
    context, so contexts never see each other's numbers.
    """

    def __init__(self, tree: JointTree, body_a, p_a, body_b, p_b, params, rest_lengths, bilateral: bool):
        nj, nb, n, nv = len(tree.kind), tree.num_bodies, len(body_a), tree.num_velocities
        self.rows = {"joints": nj, "cables": n, "joint_consts": nj, "joint_scratch": nj, "cable_consts": n,
                     "commands": n, "bodies": nb, "wrenches": nb, "out": nv + 3 * n}
        header = np.zeros(_HEADER, dtype=np.int64)
        header[[_H_NJ, _H_NB, _H_N, _H_NQ, _H_NV, _H_BILATERAL]] = (nj, nb, n, tree.num_positions, nv,
                                                                   int(bool(bilateral)))
        tables = {"joints": np.stack([tree.kind, tree.parent, tree.child, tree.q_start, tree.v_start], axis=1),
                  "cables": np.stack([np.asarray(body_a), np.asarray(body_b)], axis=1)}
        o = _HEADER
        for k, name in enumerate(_INT_BLOCKS):
            header[6 + k] = o
            o += tables[name].size
        self.ints = np.concatenate([header] + [tables[name].ravel() for name in _INT_BLOCKS]).astype(np.int64)
        o = 0
        for k, (name, width) in enumerate(_REAL_BLOCKS.items()):
            self.ints[6 + len(_INT_BLOCKS) + k] = o
            o += self.rows[name] * width
        self.ints.flags.writeable = False
        self.reals = np.zeros(o)
        self._views()
        self.joint_consts[:] = np.concatenate([tree.X_PF.reshape(nj, 12), tree.X_MC.reshape(nj, 12), tree.axis],
                                              axis=1)
        self.cable_consts[:] = np.concatenate([p_a, p_b, np.asarray(params, dtype=float).T], axis=1)
        self.commands[:, 0] = rest_lengths
        self.num_velocities = nv

    def _views(self):
        for k, (name, width) in enumerate(_REAL_BLOCKS.items()):
            o = self.ints[6 + len(_INT_BLOCKS) + k]
            view = self.reals[o:o + self.rows[name] * width]
            setattr(self, name, view if name == "out" else view.reshape(self.rows[name], width))

    def copy(self) -> "CableWorkspace":
        new = object.__new__(CableWorkspace)
        new.rows, new.ints, new.reals, new.num_velocities = self.rows, self.ints, self.reals.copy(), self.num_velocities
        new._views()
        return new

    def __deepcopy__(self, memo):
        return self.copy()


def _tree_views_py(I, Rl):
    """The workspace's tables as 2-D views: joints and cable ends (ints), the joint constants and state,
    the cable constants, the body states (reals); both kernels read them so."""
    nj, nb, n = I[_H_NJ], I[_H_NB], I[_H_N]
    return (I[I[_O_JOINTS]:I[_O_JOINTS] + 5 * nj].reshape((nj, 5)),
            I[I[_O_CABLES]:I[_O_CABLES] + 2 * n].reshape((n, 2)),
            Rl[I[_O_JC]:I[_O_JC] + 27 * nj].reshape((nj, 27)),
            Rl[I[_O_JS]:I[_O_JS] + 14 * nj].reshape((nj, 14)),
            Rl[I[_O_CC]:I[_O_CC] + 10 * n].reshape((n, 10)),
            Rl[I[_O_BODIES]:I[_O_BODIES] + 18 * nb].reshape((nb, 18)))


if numba is not None:  # inlined into the kernels
    _tree_views = numba.njit(inline="always")(_tree_views_py)
else:  # pragma: no cover
    _tree_views = _tree_views_py


def _cable_kernel_py(x, I, Rl):
    """Generalised forces, tensions, lengths, rates into the ``out`` block from the state x = [q, v]
    (the generic path's equations; the layout above)."""
    nj, nb, n, nq, nv = I[_H_NJ], I[_H_NB], I[_H_N], I[_H_NQ], I[_H_NV]
    bilateral = I[_H_BILATERAL] != 0
    J, CB, JC, JS, CC, B = _tree_views(I, Rl)
    CMD = Rl[I[_O_CMD]:I[_O_CMD] + 3 * n].reshape((n, 3))
    W = Rl[I[_O_WRENCH]:I[_O_WRENCH] + 12 * nb].reshape((nb, 12))
    out = Rl[I[_O_OUT]:I[_O_OUT] + nv + 3 * n]

    # -- forward kinematics, parents first (body 0, the world: identity, at rest) -----------------
    B[0, :] = 0.0
    B[0, 0] = B[0, 4] = B[0, 8] = 1.0
    for j in range(nj):
        kind, P, C, qs, vs = J[j, 0], J[j, 1], J[j, 2], J[j, 3], nq + J[j, 4]
        # the joint's own motion, in F: R_FM = f, p_FM = m, w_FM = w, v_FM = u
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        mx = my = mz = wx = wy = wz = ux = uy = uz = 0.0
        kx, ky, kz = JC[j, 24], JC[j, 25], JC[j, 26]
        if kind == 1:  # revolute: Rodrigues about the unit axis k
            s, c1 = np.sin(x[qs]), 1.0 - np.cos(x[qs])
            f00, f01, f02 = 1.0 - c1 * (ky * ky + kz * kz), -s * kz + c1 * kx * ky, s * ky + c1 * kx * kz
            f10, f11, f12 = s * kz + c1 * kx * ky, 1.0 - c1 * (kx * kx + kz * kz), -s * kx + c1 * ky * kz
            f20, f21, f22 = -s * ky + c1 * kx * kz, s * kx + c1 * ky * kz, 1.0 - c1 * (kx * kx + ky * ky)
            wx, wy, wz = kx * x[vs], ky * x[vs], kz * x[vs]
        elif kind == 2:  # prismatic
            mx, my, mz = kx * x[qs], ky * x[qs], kz * x[qs]
            ux, uy, uz = kx * x[vs], ky * x[vs], kz * x[vs]
        elif kind == 3:  # universal: Rx(q0) Ry(q1); w = qd0 x + qd1 Rx(q0) y
            ca, sa, cb, sb = np.cos(x[qs]), np.sin(x[qs]), np.cos(x[qs + 1]), np.sin(x[qs + 1])
            JS[j, 12], JS[j, 13] = ca, sa
            f00, f01, f02 = cb, 0.0, sb
            f10, f11, f12 = sa * sb, ca, -sa * cb
            f20, f21, f22 = -ca * sb, sa, ca * cb
            wx, wy, wz = x[vs], x[vs + 1] * ca, x[vs + 1] * sa
        elif kind == 4 or kind == 5:  # ball_rpy, rpy_floating: Rz(y) Ry(p) Rx(r)
            cr, sr = np.cos(x[qs]), np.sin(x[qs])
            cp, sp = np.cos(x[qs + 1]), np.sin(x[qs + 1])
            cy, sy = np.cos(x[qs + 2]), np.sin(x[qs + 2])
            f00, f01, f02 = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
            f10, f11, f12 = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
            f20, f21, f22 = -sp, cp * sr, cp * cr
            wx, wy, wz = x[vs], x[vs + 1], x[vs + 2]
            if kind == 5:
                mx, my, mz = x[qs + 3], x[qs + 4], x[qs + 5]
                ux, uy, uz = x[vs + 3], x[vs + 4], x[vs + 5]
        elif kind == 6:  # quaternion_floating [w, x, y, z, p]: the normalised quaternion's rotation
            qw, qx, qy, qz = x[qs], x[qs + 1], x[qs + 2], x[qs + 3]
            s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
            f00, f01, f02 = 1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qw * qz), s * (qx * qz + qw * qy)
            f10, f11, f12 = s * (qx * qy + qw * qz), 1.0 - s * (qx * qx + qz * qz), s * (qy * qz - qw * qx)
            f20, f21, f22 = s * (qx * qz - qw * qy), s * (qy * qz + qw * qx), 1.0 - s * (qx * qx + qy * qy)
            wx, wy, wz = x[vs], x[vs + 1], x[vs + 2]
            mx, my, mz = x[qs + 4], x[qs + 5], x[qs + 6]
            ux, uy, uz = x[vs + 3], x[vs + 4], x[vs + 5]
        # X_WF = X_WP X_PF; M origin = p_F + R_WF p_FM; R_WM = R_WF R_FM; X_WC = X_WM X_MC
        for r in range(3):
            for c in range(3):
                JS[j, 3 * r + c] = (B[P, 3 * r] * JC[j, c] + B[P, 3 * r + 1] * JC[j, 4 + c]
                                    + B[P, 3 * r + 2] * JC[j, 8 + c])
        for r in range(3):
            a0, a1, a2 = JS[j, 3 * r], JS[j, 3 * r + 1], JS[j, 3 * r + 2]
            pF = (B[P, 9 + r] + B[P, 3 * r] * JC[j, 3] + B[P, 3 * r + 1] * JC[j, 7]
                  + B[P, 3 * r + 2] * JC[j, 11])
            pM = pF + a0 * mx + a1 * my + a2 * mz
            JS[j, 9 + r] = pM
            m0 = a0 * f00 + a1 * f10 + a2 * f20  # row r of R_WM
            m1 = a0 * f01 + a1 * f11 + a2 * f21
            m2 = a0 * f02 + a1 * f12 + a2 * f22
            for c in range(3):
                B[C, 3 * r + c] = m0 * JC[j, 12 + c] + m1 * JC[j, 16 + c] + m2 * JC[j, 20 + c]
            B[C, 9 + r] = pM + m0 * JC[j, 15] + m1 * JC[j, 19] + m2 * JC[j, 23]
            # angular velocity R_WF w_FM (row r), the slide's velocity R_WF v_FM
            B[C, 12 + r] = B[P, 12 + r] + (a0 * wx + a1 * wy + a2 * wz)
            B[C, 15 + r] = B[P, 15 + r] + (a0 * ux + a1 * uy + a2 * uz)
        # v_C += w_P x (p_C - p_P) + (R_WF w_FM) x (p_C - p_M)
        gx, gy, gz = B[C, 12] - B[P, 12], B[C, 13] - B[P, 13], B[C, 14] - B[P, 14]
        dx, dy, dz = B[C, 9] - B[P, 9], B[C, 10] - B[P, 10], B[C, 11] - B[P, 11]
        ex, ey, ez = B[C, 9] - JS[j, 9], B[C, 10] - JS[j, 10], B[C, 11] - JS[j, 11]
        B[C, 15] += (B[P, 13] * dz - B[P, 14] * dy) + (gy * ez - gz * ey)
        B[C, 16] += (B[P, 14] * dx - B[P, 12] * dz) + (gz * ex - gx * ez)
        B[C, 17] += (B[P, 12] * dy - B[P, 13] * dx) + (gx * ey - gy * ex)

    # -- cables: ends, length, rate, the force law, body wrenches ---------------------------------
    W[:, :] = 0.0
    for i in range(n):
        sa, sb = CB[i, 0], CB[i, 1]
        ax = B[sa, 0] * CC[i, 0] + B[sa, 1] * CC[i, 1] + B[sa, 2] * CC[i, 2]  # arms R p_B
        ay = B[sa, 3] * CC[i, 0] + B[sa, 4] * CC[i, 1] + B[sa, 5] * CC[i, 2]
        az = B[sa, 6] * CC[i, 0] + B[sa, 7] * CC[i, 1] + B[sa, 8] * CC[i, 2]
        bx = B[sb, 0] * CC[i, 3] + B[sb, 1] * CC[i, 4] + B[sb, 2] * CC[i, 5]
        by = B[sb, 3] * CC[i, 3] + B[sb, 4] * CC[i, 4] + B[sb, 5] * CC[i, 5]
        bz = B[sb, 6] * CC[i, 3] + B[sb, 7] * CC[i, 4] + B[sb, 8] * CC[i, 5]
        dx = (B[sb, 9] + bx) - (B[sa, 9] + ax)
        dy = (B[sb, 10] + by) - (B[sa, 10] + ay)
        dz = (B[sb, 11] + bz) - (B[sa, 11] + az)
        vax = B[sa, 15] + (B[sa, 13] * az - B[sa, 14] * ay)  # v_Bo + w x arm
        vay = B[sa, 16] + (B[sa, 14] * ax - B[sa, 12] * az)
        vaz = B[sa, 17] + (B[sa, 12] * ay - B[sa, 13] * ax)
        vbx = B[sb, 15] + (B[sb, 13] * bz - B[sb, 14] * by)
        vby = B[sb, 16] + (B[sb, 14] * bx - B[sb, 12] * bz)
        vbz = B[sb, 17] + (B[sb, 12] * by - B[sb, 13] * bx)
        L = np.sqrt(dx * dx + dy * dy + dz * dz)
        Ls = L if L > 0.0 else 1.0  # coincident ends: no direction (as in the generic path)
        ux, uy, uz = dx / Ls, dy / Ls, dz / Ls
        Ld = ux * (vbx - vax) + uy * (vby - vay) + uz * (vbz - vaz)
        k_s, b_s, l_a00, c_a = CC[i, 6], CC[i, 7], CC[i, 8], CC[i, 9]
        L0, delta, delta_dot = CMD[i, 0], CMD[i, 1], CMD[i, 2]
        # cable_law.tension, transcribed (eqs. 9.28, 9.29, 9.39; see the module docstring)
        k = k_s / ((L0 - l_a00) + k_s * c_a)
        f = k * (L - L0 - delta) + b_s * (Ld - delta_dot) / (L0 - l_a00)
        if not bilateral:
            stretch = L - L0 - delta
            if not (stretch > 0.0 and f > 0.0):
                f = 0.0
        out[nv + i] = f
        out[nv + n + i] = L
        out[nv + 2 * n + i] = Ld
        fx, fy, fz = f * ux, f * uy, f * uz
        W[sa, 0] += ay * fz - az * fy
        W[sa, 1] += az * fx - ax * fz
        W[sa, 2] += ax * fy - ay * fx
        W[sa, 3] += fx
        W[sa, 4] += fy
        W[sa, 5] += fz
        W[sb, 0] -= by * fz - bz * fy
        W[sb, 1] -= bz * fx - bx * fz
        W[sb, 2] -= bx * fy - by * fx
        W[sb, 3] -= fx
        W[sb, 4] -= fy
        W[sb, 5] -= fz

    # -- generalised forces: children first, each subtree's wrench carried to its parent -----------
    for b in range(nb):
        for r in range(6):
            W[b, 6 + r] = W[b, r]
    for r in range(nv):
        out[r] = 0.0
    for j in range(nj - 1, -1, -1):
        kind, P, C, vs = J[j, 0], J[j, 1], J[j, 2], J[j, 4]
        fx, fy, fz = W[C, 9], W[C, 10], W[C, 11]
        ex, ey, ez = B[C, 9] - JS[j, 9], B[C, 10] - JS[j, 10], B[C, 11] - JS[j, 11]
        tx = W[C, 6] + (ey * fz - ez * fy)  # moment about M's origin
        ty = W[C, 7] + (ez * fx - ex * fz)
        tz = W[C, 8] + (ex * fy - ey * fx)
        if kind == 1 or kind == 2:  # revolute (torque) / prismatic (force) along R_WF axis
            a0 = JS[j, 0] * JC[j, 24] + JS[j, 1] * JC[j, 25] + JS[j, 2] * JC[j, 26]
            a1 = JS[j, 3] * JC[j, 24] + JS[j, 4] * JC[j, 25] + JS[j, 5] * JC[j, 26]
            a2 = JS[j, 6] * JC[j, 24] + JS[j, 7] * JC[j, 25] + JS[j, 8] * JC[j, 26]
            if kind == 1:
                out[vs] = a0 * tx + a1 * ty + a2 * tz
            else:
                out[vs] = a0 * fx + a1 * fy + a2 * fz
        elif kind == 3:  # universal: about F's x, then about Rx(q0) y = cos q0 F_y + sin q0 F_z
            ca, sa = JS[j, 12], JS[j, 13]
            out[vs] = JS[j, 0] * tx + JS[j, 3] * ty + JS[j, 6] * tz
            out[vs + 1] = ((ca * JS[j, 1] + sa * JS[j, 2]) * tx + (ca * JS[j, 4] + sa * JS[j, 5]) * ty
                           + (ca * JS[j, 7] + sa * JS[j, 8]) * tz)
        elif kind >= 4:  # ball and floating joints: R_WF^T t_M (and R_WF^T f)
            for r in range(3):
                out[vs + r] = JS[j, r] * tx + JS[j, 3 + r] * ty + JS[j, 6 + r] * tz
            if kind >= 5:
                for r in range(3):
                    out[vs + 3 + r] = JS[j, r] * fx + JS[j, 3 + r] * fy + JS[j, 6 + r] * fz
        dx, dy, dz = B[C, 9] - B[P, 9], B[C, 10] - B[P, 10], B[C, 11] - B[P, 11]
        W[P, 6] += W[C, 6] + (dy * fz - dz * fy)
        W[P, 7] += W[C, 7] + (dz * fx - dx * fz)
        W[P, 8] += W[C, 8] + (dx * fy - dy * fx)
        W[P, 9] += fx
        W[P, 10] += fy
        W[P, 11] += fz


if numba is not None:
    cable_kernel = numba.njit(cache=True, nogil=True, error_model="numpy")(_cable_kernel_py)
else:  # pragma: no cover
    cable_kernel = None


def _cable_jacobian_py(I, Rl, Jout):
    """The cable length Jacobian dL/dv (n x nv, plant velocity order) into ``Jout``, at the state of the
    last :func:`cable_kernel` call on the same workspace (its body poses, joint frames R_WF and M
    origins): row i is u_i . (dp_b/dv - dp_a/dv) with u_i the unit vector from end a to end b, so
    J v = the length rates and -J^T t the cables' generalised forces.

    An end point p on body B moves with every joint on the path from B to the world: per unit v_k of a
    rotation about axis a (through the joint's M origin p_M) by a x (p - p_M), per unit v_k of a slide
    along a by a; so u . dp/dv_k = a . ((p - p_M) x u) or a . u (the axes of the generalised-force pass
    above)."""
    nj, nb, n = I[_H_NJ], I[_H_NB], I[_H_N]
    J, CB, JC, JS, CC, B = _tree_views(I, Rl)
    placing = np.full(nb, -1, dtype=np.int64)  # the joint whose child a body is (-1: the world)
    for j in range(nj):
        placing[J[j, 2]] = j
    Jout[:, :] = 0.0
    pts = np.empty((2, 3))
    for i in range(n):
        # both ends in world, the unit vector a -> b
        for e in range(2):
            s, o = CB[i, e], 3 * e
            for r in range(3):
                pts[e, r] = B[s, 9 + r] + (B[s, 3 * r] * CC[i, o] + B[s, 3 * r + 1] * CC[i, o + 1]
                                           + B[s, 3 * r + 2] * CC[i, o + 2])
        dx, dy, dz = pts[1, 0] - pts[0, 0], pts[1, 1] - pts[0, 1], pts[1, 2] - pts[0, 2]
        L = np.sqrt(dx * dx + dy * dy + dz * dz)
        Ls = L if L > 0.0 else 1.0  # coincident ends: no direction (as in the kernel)
        ux, uy, uz = dx / Ls, dy / Ls, dz / Ls
        for e in range(2):
            sign = 1.0 if e == 1 else -1.0
            px, py, pz = pts[e, 0], pts[e, 1], pts[e, 2]
            j = placing[CB[i, e]]
            while j >= 0:
                kind, vs = J[j, 0], J[j, 4]
                ex, ey, ez = px - JS[j, 9], py - JS[j, 10], pz - JS[j, 11]
                # (p - p_M) x u: what an angular axis is dotted with
                cx, cy, cz = ey * uz - ez * uy, ez * ux - ex * uz, ex * uy - ey * ux
                # the generalised-force pass's projection with t = (p - p_M) x u, f = u, written out again:
                # one inlined helper for both costs the cable kernel 10 % and this one 70 % (numba 0.68)
                if kind == 1 or kind == 2:  # revolute / prismatic about / along R_WF axis
                    a0 = JS[j, 0] * JC[j, 24] + JS[j, 1] * JC[j, 25] + JS[j, 2] * JC[j, 26]
                    a1 = JS[j, 3] * JC[j, 24] + JS[j, 4] * JC[j, 25] + JS[j, 5] * JC[j, 26]
                    a2 = JS[j, 6] * JC[j, 24] + JS[j, 7] * JC[j, 25] + JS[j, 8] * JC[j, 26]
                    if kind == 1:
                        Jout[i, vs] += sign * (a0 * cx + a1 * cy + a2 * cz)
                    else:
                        Jout[i, vs] += sign * (a0 * ux + a1 * uy + a2 * uz)
                elif kind == 3:  # universal: F's x, then Rx(q0) y = cos q0 F_y + sin q0 F_z
                    ca, sa = JS[j, 12], JS[j, 13]
                    Jout[i, vs] += sign * (JS[j, 0] * cx + JS[j, 3] * cy + JS[j, 6] * cz)
                    Jout[i, vs + 1] += sign * ((ca * JS[j, 1] + sa * JS[j, 2]) * cx
                                               + (ca * JS[j, 4] + sa * JS[j, 5]) * cy
                                               + (ca * JS[j, 7] + sa * JS[j, 8]) * cz)
                elif kind >= 4:  # ball and floating joints: the columns of R_WF (angular, then linear)
                    for r in range(3):
                        Jout[i, vs + r] += sign * (JS[j, r] * cx + JS[j, 3 + r] * cy + JS[j, 6 + r] * cz)
                    if kind >= 5:
                        for r in range(3):
                            Jout[i, vs + 3 + r] += sign * (JS[j, r] * ux + JS[j, 3 + r] * uy + JS[j, 6 + r] * uz)
                j = placing[J[j, 1]]


if numba is not None:
    cable_jacobian = numba.njit(cache=True, nogil=True, error_model="numpy")(_cable_jacobian_py)
else:  # pragma: no cover
    cable_jacobian = _cable_jacobian_py


def _rest_lengths_for_moving_tension_py(F, L, L_dot, k_s, b_s, l_a00, c_a, delta, delta_dot, tol, max_iter,
                                        out, scratch):
    """:func:`tensdrake.cable_law.rest_length_for_moving_tension` transcribed (the same operations in
    the same order, every cable iterated until all have converged, so the same numbers bit for bit; a
    test holds them so): the rest lengths into ``out``; returns the iterations used, or -1 without
    convergence in ``max_iter``."""
    n = F.shape[0]
    for i in range(n):  # eq. 9.30 for the whole tension: the start
        out[i] = (k_s[i] * (L[i] - delta[i]) + F[i] * (l_a00[i] - k_s[i] * c_a[i])) / (F[i] + k_s[i])
    for it in range(max_iter):
        done = True
        for i in range(n):
            G = F[i] - b_s[i] * (L_dot[i] - delta_dot[i]) / (out[i] - l_a00[i])  # minus the damping force
            new = (k_s[i] * (L[i] - delta[i]) + G * (l_a00[i] - k_s[i] * c_a[i])) / (G + k_s[i])
            if not (abs(new - out[i]) <= tol * max(1.0, abs(out[i]))):
                done = False
            scratch[i] = new
        for i in range(n):
            out[i] = scratch[i]
        if done:
            return it + 1
    return -1


if numba is not None:
    rest_lengths_for_moving_tension = numba.njit(cache=True, nogil=True, error_model="numpy")(
        _rest_lengths_for_moving_tension_py)
else:  # pragma: no cover
    rest_lengths_for_moving_tension = _rest_lengths_for_moving_tension_py


def _set_commands_py(commands, L0, delta, delta_dot, floor):
    """The workspace's command columns [L0, delta, delta_dot] written in one pass; returns the first cable
    whose rest length does not exceed ``floor`` (its piezo stack's rest length; NaN counts), else -1."""
    bad = -1
    for i in range(commands.shape[0]):
        commands[i, 0], commands[i, 1], commands[i, 2] = L0[i], delta[i], delta_dot[i]
        if bad < 0 and not L0[i] > floor[i]:
            bad = i
    return bad


if numba is not None:
    set_commands = numba.njit(cache=True, nogil=True)(_set_commands_py)
else:  # pragma: no cover
    set_commands = _set_commands_py
