"""Cable forces in generalised coordinates: joint-tree kinematics from the state vector, the appendix-B
force law, and the generalised forces J^T t, written twice with the same equations.

* :func:`generic_cable_state`: numpy on float or object (Drake AutoDiffXd) arrays, calling
  :func:`tensdrake.cable_law.tension`; what ``Linearize`` and ``FirstOrderTaylorApproximation`` run.
* :func:`cable_kernel`: the same arithmetic as one numba-compiled loop over joints and cables, on the
  flat arrays of a :class:`CableWorkspace` (numba checks the type of every argument on every call,
  ~0.2 us each: three flat arrays instead of twenty). The loop carries a transcription of
  ``cable_law.tension`` (a numba-cached kernel cannot call into another module: its cache would not
  notice that module changing); tests hold it equal to the law bit for bit.

The tree (:class:`JointTree`) is a list of joints, parents before children, each joining frame F, fixed
on the parent body, to frame M, fixed on the child body, with the coordinates of Drake's joints of the
same kind (so the state vector of a MultibodyPlant is read as it is; ``systems.cables.joint_tree``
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
        wb = w[body]
        omega_x_arm = np.stack([wb[:, 1] * arm[:, 2] - wb[:, 2] * arm[:, 1],
                                wb[:, 2] * arm[:, 0] - wb[:, 0] * arm[:, 2],
                                wb[:, 0] * arm[:, 1] - wb[:, 1] * arm[:, 0]], axis=1)
        ends.append((p[body] + arm, vel[body] + omega_x_arm, arm))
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
    F = np.zeros((tree.num_bodies, 6), dtype=length.dtype)
    for i in range(len(T)):
        F[body_a[i], :3] = F[body_a[i], :3] + _cross(arm_a[i], f_a[i])
        F[body_a[i], 3:] = F[body_a[i], 3:] + f_a[i]
        F[body_b[i], :3] = F[body_b[i], :3] - _cross(arm_b[i], f_a[i])
        F[body_b[i], 3:] = F[body_b[i], 3:] - f_a[i]
    tau = tree_generalized_forces(tree, x, p, RWF, pM, F)
    return tau, T, length, rate, F


# --------------------------------------------------------------------------------------------------
# The compiled path
# --------------------------------------------------------------------------------------------------

# Header of the integer array: counts, then the offsets of every block (ints first, then reals). The
# kernel reads offsets from fixed header slots (_O_<BLOCK>), so the layout is written down once, here.
_H_NJ, _H_NB, _H_N, _H_NQ, _H_NV, _H_BILATERAL = range(6)
_INT_BLOCKS = ("joints", "cables")
_REAL_BLOCKS = ("X_PF", "X_MC", "axis", "p_a", "p_b", "params", "L0", "delta", "delta_dot",
                "R", "p", "w", "v", "F", "acc", "RWF", "pM")
_HEADER = 6 + len(_INT_BLOCKS) + len(_REAL_BLOCKS)
_SLOT = {name: 6 + k for k, name in enumerate(_INT_BLOCKS + _REAL_BLOCKS)}  # header slot of each offset
(_O_JOINTS, _O_CABLES, _O_XPF, _O_XMC, _O_AXIS, _O_PA, _O_PB, _O_PARAMS, _O_L0, _O_DELTA, _O_DDOT,
 _O_R, _O_P, _O_W, _O_V, _O_F, _O_ACC, _O_RWF, _O_PM) = (_SLOT[k] for k in _INT_BLOCKS + _REAL_BLOCKS)


def _blk_py(a, I, slot, size):
    """The block of flat array ``a`` whose offset sits in header slot ``slot``."""
    return a[I[slot]:I[slot] + size]


_blk = numba.njit(inline="always")(_blk_py) if numba is not None else _blk_py


class CableWorkspace:
    """The tables and buffers of :func:`cable_kernel` in one int64 and one float64 array.

    Attributes are numpy views into them: write ``L0``, ``delta``, ``delta_dot`` (n) before a call,
    read ``F`` (nb, 6), ``R``, ``p`` after. One workspace serves one caller at a time.
    """

    def __init__(self, tree: JointTree, body_a, p_a, body_b, p_b, params, rest_lengths, bilateral: bool):
        nj, nb, n = len(tree.kind), tree.num_bodies, len(body_a)
        ints = {"joints": np.stack([tree.kind, tree.parent, tree.child, tree.q_start, tree.v_start], axis=1),
                "cables": np.stack([np.asarray(body_a), np.asarray(body_b)], axis=1)}
        shapes = {"X_PF": (nj, 3, 4), "X_MC": (nj, 3, 4), "axis": (nj, 3), "p_a": (n, 3), "p_b": (n, 3),
                  "params": (4, n), "L0": (n,), "delta": (n,), "delta_dot": (n,), "R": (nb, 3, 3),
                  "p": (nb, 3), "w": (nb, 3), "v": (nb, 3), "F": (nb, 6), "acc": (nb, 6),
                  "RWF": (nj, 3, 3), "pM": (nj, 3)}
        header = np.zeros(_HEADER, dtype=np.int64)
        header[[_H_NJ, _H_NB, _H_N, _H_NQ, _H_NV, _H_BILATERAL]] = (nj, nb, n, tree.num_positions,
                                                                   tree.num_velocities, int(bool(bilateral)))
        o = _HEADER
        for name in _INT_BLOCKS:
            header[_SLOT[name]] = o
            o += ints[name].size
        self.ints = np.concatenate([header] + [ints[name].ravel() for name in _INT_BLOCKS]).astype(np.int64)
        o, offsets = 0, {}
        for name in _REAL_BLOCKS:
            offsets[name] = o
            self.ints[_SLOT[name]] = o
            o += int(np.prod(shapes[name]))
        self.reals = np.zeros(o)
        for name in _REAL_BLOCKS:
            view = self.reals[offsets[name]:offsets[name] + int(np.prod(shapes[name]))].reshape(shapes[name])
            setattr(self, name, view)
        self.X_PF[:], self.X_MC[:], self.axis[:] = tree.X_PF, tree.X_MC, tree.axis
        self.p_a[:], self.p_b[:] = p_a, p_b
        self.params[:] = np.asarray(params, dtype=float)
        self.rest_lengths = np.array(rest_lengths, dtype=float)  # the defaults (NaN: none)
        self.L0[:] = self.rest_lengths
        self.num_outputs = tree.num_velocities + 3 * n


def _cable_kernel_py(x, I, Rl, out):
    """tau, tension, length, rate into ``out`` (nv + 3n) from state x; F, R, p, ... into the workspace.

    Returns -1, or the first cable whose rest length does not exceed its piezo stack's (eq. 9.20; NaN
    included): then nothing is computed.
    """
    nj, nb, n, nq, nv = I[_H_NJ], I[_H_NB], I[_H_N], I[_H_NQ], I[_H_NV]
    bilateral = I[_H_BILATERAL] != 0
    J = _blk(I, I, _O_JOINTS, 5 * nj).reshape((nj, 5))
    CB = _blk(I, I, _O_CABLES, 2 * n).reshape((n, 2))
    X_PF = _blk(Rl, I, _O_XPF, 12 * nj).reshape((nj, 3, 4))
    X_MC = _blk(Rl, I, _O_XMC, 12 * nj).reshape((nj, 3, 4))
    AX = _blk(Rl, I, _O_AXIS, 3 * nj).reshape((nj, 3))
    PA = _blk(Rl, I, _O_PA, 3 * n).reshape((n, 3))
    PB = _blk(Rl, I, _O_PB, 3 * n).reshape((n, 3))
    PAR = _blk(Rl, I, _O_PARAMS, 4 * n).reshape((4, n))
    L0, DL, DD = _blk(Rl, I, _O_L0, n), _blk(Rl, I, _O_DELTA, n), _blk(Rl, I, _O_DDOT, n)
    R = _blk(Rl, I, _O_R, 9 * nb).reshape((nb, 3, 3))
    p = _blk(Rl, I, _O_P, 3 * nb).reshape((nb, 3))
    w = _blk(Rl, I, _O_W, 3 * nb).reshape((nb, 3))
    v = _blk(Rl, I, _O_V, 3 * nb).reshape((nb, 3))
    F = _blk(Rl, I, _O_F, 6 * nb).reshape((nb, 6))
    acc = _blk(Rl, I, _O_ACC, 6 * nb).reshape((nb, 6))
    RWF = _blk(Rl, I, _O_RWF, 9 * nj).reshape((nj, 3, 3))
    pM = _blk(Rl, I, _O_PM, 3 * nj).reshape((nj, 3))
    for i in range(n):
        if not L0[i] > PAR[2, i]:
            return i

    RFM = np.empty((3, 3))
    RWM = np.empty((3, 3))
    pFM = np.empty(3)
    wFM = np.empty(3)
    vFM = np.empty(3)
    R[0, :, :] = 0.0
    R[0, 0, 0] = R[0, 1, 1] = R[0, 2, 2] = 1.0
    p[0, :] = 0.0
    w[0, :] = 0.0
    v[0, :] = 0.0
    # -- forward kinematics, parents first -------------------------------------------------------
    for j in range(nj):
        kind, P, C, qs, vs = J[j, 0], J[j, 1], J[j, 2], J[j, 3], nq + J[j, 4]
        pFM[:] = 0.0
        wFM[:] = 0.0
        vFM[:] = 0.0
        RFM[:, :] = 0.0
        if kind == 0:  # weld
            RFM[0, 0] = RFM[1, 1] = RFM[2, 2] = 1.0
        elif kind == 1:  # revolute: Rodrigues about the unit axis
            kx, ky, kz = AX[j, 0], AX[j, 1], AX[j, 2]
            s, c1 = np.sin(x[qs]), 1.0 - np.cos(x[qs])
            RFM[0, 0] = 1.0 - c1 * (ky * ky + kz * kz)
            RFM[0, 1] = -s * kz + c1 * kx * ky
            RFM[0, 2] = s * ky + c1 * kx * kz
            RFM[1, 0] = s * kz + c1 * kx * ky
            RFM[1, 1] = 1.0 - c1 * (kx * kx + kz * kz)
            RFM[1, 2] = -s * kx + c1 * ky * kz
            RFM[2, 0] = -s * ky + c1 * kx * kz
            RFM[2, 1] = s * kx + c1 * ky * kz
            RFM[2, 2] = 1.0 - c1 * (kx * kx + ky * ky)
            for r in range(3):
                wFM[r] = AX[j, r] * x[vs]
        elif kind == 2:  # prismatic
            RFM[0, 0] = RFM[1, 1] = RFM[2, 2] = 1.0
            for r in range(3):
                pFM[r] = AX[j, r] * x[qs]
                vFM[r] = AX[j, r] * x[vs]
        elif kind == 3:  # universal: Rx(q0) Ry(q1); w = qd0 x + qd1 Rx(q0) y
            ca, sa, cb, sb = np.cos(x[qs]), np.sin(x[qs]), np.cos(x[qs + 1]), np.sin(x[qs + 1])
            RFM[0, 0], RFM[0, 1], RFM[0, 2] = cb, 0.0, sb
            RFM[1, 0], RFM[1, 1], RFM[1, 2] = sa * sb, ca, -sa * cb
            RFM[2, 0], RFM[2, 1], RFM[2, 2] = -ca * sb, sa, ca * cb
            wFM[0], wFM[1], wFM[2] = x[vs], x[vs + 1] * ca, x[vs + 1] * sa
        elif kind == 4 or kind == 5:  # ball_rpy, rpy_floating: Rz(y) Ry(p) Rx(r)
            cr, sr = np.cos(x[qs]), np.sin(x[qs])
            cp, sp = np.cos(x[qs + 1]), np.sin(x[qs + 1])
            cy, sy = np.cos(x[qs + 2]), np.sin(x[qs + 2])
            RFM[0, 0], RFM[0, 1], RFM[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
            RFM[1, 0], RFM[1, 1], RFM[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
            RFM[2, 0], RFM[2, 1], RFM[2, 2] = -sp, cp * sr, cp * cr
            for r in range(3):
                wFM[r] = x[vs + r]
            if kind == 5:
                for r in range(3):
                    pFM[r] = x[qs + 3 + r]
                    vFM[r] = x[vs + 3 + r]
        else:  # quaternion_floating [w, x, y, z, p]: the rotation of the normalised quaternion
            qw, qx, qy, qz = x[qs], x[qs + 1], x[qs + 2], x[qs + 3]
            s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
            RFM[0, 0], RFM[0, 1], RFM[0, 2] = 1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qw * qz), s * (qx * qz + qw * qy)
            RFM[1, 0], RFM[1, 1], RFM[1, 2] = s * (qx * qy + qw * qz), 1.0 - s * (qx * qx + qz * qz), s * (qy * qz - qw * qx)
            RFM[2, 0], RFM[2, 1], RFM[2, 2] = s * (qx * qz - qw * qy), s * (qy * qz + qw * qx), 1.0 - s * (qx * qx + qy * qy)
            for r in range(3):
                wFM[r] = x[vs + r]
                pFM[r] = x[qs + 4 + r]
                vFM[r] = x[vs + 3 + r]
        # X_WF = X_WP X_PF, X_WM = X_WF X_FM, X_WC = X_WM X_MC
        for r in range(3):
            for c in range(3):
                RWF[j, r, c] = R[P, r, 0] * X_PF[j, 0, c] + R[P, r, 1] * X_PF[j, 1, c] + R[P, r, 2] * X_PF[j, 2, c]
        for r in range(3):
            pF = p[P, r] + R[P, r, 0] * X_PF[j, 0, 3] + R[P, r, 1] * X_PF[j, 1, 3] + R[P, r, 2] * X_PF[j, 2, 3]
            pM[j, r] = pF + RWF[j, r, 0] * pFM[0] + RWF[j, r, 1] * pFM[1] + RWF[j, r, 2] * pFM[2]
            for c in range(3):
                RWM[r, c] = RWF[j, r, 0] * RFM[0, c] + RWF[j, r, 1] * RFM[1, c] + RWF[j, r, 2] * RFM[2, c]
        for r in range(3):
            for c in range(3):
                R[C, r, c] = RWM[r, 0] * X_MC[j, 0, c] + RWM[r, 1] * X_MC[j, 1, c] + RWM[r, 2] * X_MC[j, 2, c]
            p[C, r] = pM[j, r] + RWM[r, 0] * X_MC[j, 0, 3] + RWM[r, 1] * X_MC[j, 1, 3] + RWM[r, 2] * X_MC[j, 2, 3]
        # w_C = w_P + R_WF w_FM; v_C = v_P + w_P x (p_C - p_P) + R_WF v_FM + (R_WF w_FM) x (p_C - p_M)
        wr0 = RWF[j, 0, 0] * wFM[0] + RWF[j, 0, 1] * wFM[1] + RWF[j, 0, 2] * wFM[2]
        wr1 = RWF[j, 1, 0] * wFM[0] + RWF[j, 1, 1] * wFM[1] + RWF[j, 1, 2] * wFM[2]
        wr2 = RWF[j, 2, 0] * wFM[0] + RWF[j, 2, 1] * wFM[1] + RWF[j, 2, 2] * wFM[2]
        w[C, 0], w[C, 1], w[C, 2] = w[P, 0] + wr0, w[P, 1] + wr1, w[P, 2] + wr2
        dx, dy, dz = p[C, 0] - p[P, 0], p[C, 1] - p[P, 1], p[C, 2] - p[P, 2]
        mx, my, mz = p[C, 0] - pM[j, 0], p[C, 1] - pM[j, 1], p[C, 2] - pM[j, 2]
        v[C, 0] = (v[P, 0] + (w[P, 1] * dz - w[P, 2] * dy) + (wr1 * mz - wr2 * my)
                   + RWF[j, 0, 0] * vFM[0] + RWF[j, 0, 1] * vFM[1] + RWF[j, 0, 2] * vFM[2])
        v[C, 1] = (v[P, 1] + (w[P, 2] * dx - w[P, 0] * dz) + (wr2 * mx - wr0 * mz)
                   + RWF[j, 1, 0] * vFM[0] + RWF[j, 1, 1] * vFM[1] + RWF[j, 1, 2] * vFM[2])
        v[C, 2] = (v[P, 2] + (w[P, 0] * dy - w[P, 1] * dx) + (wr0 * my - wr1 * mx)
                   + RWF[j, 2, 0] * vFM[0] + RWF[j, 2, 1] * vFM[1] + RWF[j, 2, 2] * vFM[2])

    # -- cables: ends, length, rate, the force law, body wrenches ---------------------------------
    F[:, :] = 0.0
    for i in range(n):
        sa, sb = CB[i, 0], CB[i, 1]
        ax = R[sa, 0, 0] * PA[i, 0] + R[sa, 0, 1] * PA[i, 1] + R[sa, 0, 2] * PA[i, 2]
        ay = R[sa, 1, 0] * PA[i, 0] + R[sa, 1, 1] * PA[i, 1] + R[sa, 1, 2] * PA[i, 2]
        az = R[sa, 2, 0] * PA[i, 0] + R[sa, 2, 1] * PA[i, 1] + R[sa, 2, 2] * PA[i, 2]
        bx = R[sb, 0, 0] * PB[i, 0] + R[sb, 0, 1] * PB[i, 1] + R[sb, 0, 2] * PB[i, 2]
        by = R[sb, 1, 0] * PB[i, 0] + R[sb, 1, 1] * PB[i, 1] + R[sb, 1, 2] * PB[i, 2]
        bz = R[sb, 2, 0] * PB[i, 0] + R[sb, 2, 1] * PB[i, 1] + R[sb, 2, 2] * PB[i, 2]
        dx = (p[sb, 0] + bx) - (p[sa, 0] + ax)
        dy = (p[sb, 1] + by) - (p[sa, 1] + ay)
        dz = (p[sb, 2] + bz) - (p[sa, 2] + az)
        vax = v[sa, 0] + (w[sa, 1] * az - w[sa, 2] * ay)
        vay = v[sa, 1] + (w[sa, 2] * ax - w[sa, 0] * az)
        vaz = v[sa, 2] + (w[sa, 0] * ay - w[sa, 1] * ax)
        vbx = v[sb, 0] + (w[sb, 1] * bz - w[sb, 2] * by)
        vby = v[sb, 1] + (w[sb, 2] * bx - w[sb, 0] * bz)
        vbz = v[sb, 2] + (w[sb, 0] * by - w[sb, 1] * bx)
        L = np.sqrt(dx * dx + dy * dy + dz * dz)
        Ls = L if L > 0.0 else 1.0  # coincident ends: no direction (as in the generic path)
        ux, uy, uz = dx / Ls, dy / Ls, dz / Ls
        Ld = ux * (vbx - vax) + uy * (vby - vay) + uz * (vbz - vaz)
        k_s, b_s, l_a00, c_a = PAR[0, i], PAR[1, i], PAR[2, i], PAR[3, i]
        # cable_law.tension, transcribed (eqs. 9.28, 9.29, 9.39; see the module docstring)
        k = k_s / ((L0[i] - l_a00) + k_s * c_a)
        f = k * (L - L0[i] - DL[i]) + b_s * (Ld - DD[i]) / (L0[i] - l_a00)
        if not bilateral:
            stretch = L - L0[i] - DL[i]
            if not (stretch > 0.0 and f > 0.0):
                f = 0.0
        out[nv + i] = f
        out[nv + n + i] = L
        out[nv + 2 * n + i] = Ld
        fx, fy, fz = f * ux, f * uy, f * uz
        F[sa, 0] += ay * fz - az * fy
        F[sa, 1] += az * fx - ax * fz
        F[sa, 2] += ax * fy - ay * fx
        F[sa, 3] += fx
        F[sa, 4] += fy
        F[sa, 5] += fz
        F[sb, 0] -= by * fz - bz * fy
        F[sb, 1] -= bz * fx - bx * fz
        F[sb, 2] -= bx * fy - by * fx
        F[sb, 3] -= fx
        F[sb, 4] -= fy
        F[sb, 5] -= fz

    # -- generalised forces: children first, each subtree's wrench carried to its parent -----------
    acc[:, :] = F
    for r in range(nv):
        out[r] = 0.0
    for j in range(nj - 1, -1, -1):
        kind, P, C, qs, vs = J[j, 0], J[j, 1], J[j, 2], J[j, 3], J[j, 4]
        fx, fy, fz = acc[C, 3], acc[C, 4], acc[C, 5]
        mx, my, mz = p[C, 0] - pM[j, 0], p[C, 1] - pM[j, 1], p[C, 2] - pM[j, 2]
        tx = acc[C, 0] + (my * fz - mz * fy)  # moment about M's origin
        ty = acc[C, 1] + (mz * fx - mx * fz)
        tz = acc[C, 2] + (mx * fy - my * fx)
        if kind == 1 or kind == 2:  # revolute (torque) / prismatic (force) along R_WF axis
            a0 = RWF[j, 0, 0] * AX[j, 0] + RWF[j, 0, 1] * AX[j, 1] + RWF[j, 0, 2] * AX[j, 2]
            a1 = RWF[j, 1, 0] * AX[j, 0] + RWF[j, 1, 1] * AX[j, 1] + RWF[j, 1, 2] * AX[j, 2]
            a2 = RWF[j, 2, 0] * AX[j, 0] + RWF[j, 2, 1] * AX[j, 1] + RWF[j, 2, 2] * AX[j, 2]
            if kind == 1:
                out[vs] = a0 * tx + a1 * ty + a2 * tz
            else:
                out[vs] = a0 * fx + a1 * fy + a2 * fz
        elif kind == 3:  # universal: about F's x, then about Rx(q0) y
            ca, sa = np.cos(x[qs]), np.sin(x[qs])
            out[vs] = RWF[j, 0, 0] * tx + RWF[j, 1, 0] * ty + RWF[j, 2, 0] * tz
            out[vs + 1] = ((ca * RWF[j, 0, 1] + sa * RWF[j, 0, 2]) * tx + (ca * RWF[j, 1, 1] + sa * RWF[j, 1, 2]) * ty
                           + (ca * RWF[j, 2, 1] + sa * RWF[j, 2, 2]) * tz)
        elif kind >= 4:  # ball and floating joints: R_WF^T t_M (and R_WF^T f)
            for r in range(3):
                out[vs + r] = RWF[j, 0, r] * tx + RWF[j, 1, r] * ty + RWF[j, 2, r] * tz
            if kind >= 5:
                for r in range(3):
                    out[vs + 3 + r] = RWF[j, 0, r] * fx + RWF[j, 1, r] * fy + RWF[j, 2, r] * fz
        dx, dy, dz = p[C, 0] - p[P, 0], p[C, 1] - p[P, 1], p[C, 2] - p[P, 2]
        acc[P, 0] += acc[C, 0] + (dy * fz - dz * fy)
        acc[P, 1] += acc[C, 1] + (dz * fx - dx * fz)
        acc[P, 2] += acc[C, 2] + (dx * fy - dy * fx)
        acc[P, 3] += fx
        acc[P, 4] += fy
        acc[P, 5] += fz
    return -1


if numba is not None:
    cable_kernel = numba.njit(cache=True, nogil=True, error_model="numpy")(_cable_kernel_py)
else:  # pragma: no cover
    cable_kernel = None
