"""The computed-torque law's arithmetic, compiled: what one CTC sample runs besides Drake's inverse dynamics.

``tensdrake.systems.controllers.computed_torque`` calls, per sample, :func:`commanded_acceleration`
(and :func:`predict` for the held spool rate), the plant's inverse dynamics, then :func:`rest_lengths`:
the cable kinematics of :mod:`tensdrake.tree_kernels`, the tension solve of
:mod:`tensdrake.allocation_kernels` and the exact inversion of the force law, in one compiled call
with preallocated buffers. The coordinate maps N(q) (q_dot = N v) are Drake's for the joints the
plants here use (revolute, prismatic, universal: identity; roll-pitch-yaw ball and floating joints: the
rpy rates of the angular velocity in the parent frame); tests hold them equal to
``MultibodyPlant.MapVelocityToQDot`` / ``MapQDotToVelocity``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .allocation_kernels import tension_solve
from .tree_kernels import (
    BALL_RPY,
    PRISMATIC,
    QUATERNION_FLOATING,
    REVOLUTE,
    RPY_FLOATING,
    UNIVERSAL,
    cable_jacobian,
    cable_kernel,
    rest_lengths_for_moving_tension,
)

_JIT = dict(cache=True, nogil=True, error_model="numpy")
SUPPORTED_JOINTS = ("weld", "revolute", "prismatic", "universal", "ball_rpy", "rpy_floating")


@numba.njit(**_JIT)
def map_coordinates(kind, q_start, v_start, q, a, out, to_velocity):
    """``to_velocity``: out = N(q)^-1 a (a: coordinate rates, out: velocities); else out = N(q) a. For
    rpy joints, R = Rz(y) Ry(p) Rx(r) and w (in the parent frame) = [cy cp r' - sy p', sy cp r' + cy p',
    y' - sp r']."""
    for j in range(kind.shape[0]):
        k, qs, vs = kind[j], q_start[j], v_start[j]
        if k == REVOLUTE or k == PRISMATIC:
            out[vs if to_velocity else qs] = a[qs if to_velocity else vs]
        elif k == UNIVERSAL:
            for i in range(2):
                out[(vs if to_velocity else qs) + i] = a[(qs if to_velocity else vs) + i]
        elif k == BALL_RPY or k == RPY_FLOATING:
            cp, sp = math.cos(q[qs + 1]), math.sin(q[qs + 1])
            cy, sy = math.cos(q[qs + 2]), math.sin(q[qs + 2])
            if to_velocity:
                rd, pd, yd = a[qs], a[qs + 1], a[qs + 2]
                out[vs] = cy * cp * rd - sy * pd
                out[vs + 1] = sy * cp * rd + cy * pd
                out[vs + 2] = yd - sp * rd
            else:
                wx, wy, wz = a[vs], a[vs + 1], a[vs + 2]
                rd = (cy * wx + sy * wy) / cp
                out[qs] = rd
                out[qs + 1] = cy * wy - sy * wx
                out[qs + 2] = wz + sp * rd
            if k == RPY_FLOATING:
                for i in range(3, 6):
                    out[(vs if to_velocity else qs) + i] = a[(qs if to_velocity else vs) + i]


@numba.njit(**_JIT)
def commanded_acceleration(kind, q_start, v_start, x, q_index, v_index, q_d, v_d, a_d, kp, kd, ki, integral,
                           period, scratch_q, scratch_v, vdot, new_integral):
    """v_dot* = a_d + Kp e + Kd (v_d - v) + Ki (integral + e period), e = N(q)^-1 (q_d - q), at plant state
    x (plant order) and the reference (model order) into ``vdot``; the new integral into
    ``new_integral``. A zero gain's term is skipped (it adds +-0)."""
    nq = scratch_q.shape[0]
    nv = scratch_v.shape[0]
    for i in range(q_index.shape[0]):
        scratch_q[q_index[i]] = q_d[i]
    for i in range(nq):
        scratch_q[i] -= x[i]
    map_coordinates(kind, q_start, v_start, x[:nq], scratch_q, scratch_v, True)      # e
    for i in range(v_index.shape[0]):
        vdot[v_index[i]] = a_d[i]
    for i in range(nv):
        new_integral[i] = integral[i] + scratch_v[i] * period
        vdot[i] = vdot[i] + kp * scratch_v[i]
    if kd != 0.0:
        for i in range(v_index.shape[0]):
            scratch_v[v_index[i]] = v_d[i]
        for i in range(nv):
            vdot[i] += kd * (scratch_v[i] - x[nq + i])
    if ki != 0.0:
        for i in range(nv):
            vdot[i] += ki * new_integral[i]


@numba.njit(**_JIT)
def predict(kind, q_start, v_start, x, vdot, h, scratch_v, x_next):
    """The state h ahead under the constant acceleration vdot: q + N(q) (v h + vdot h^2 / 2), v + vdot h."""
    nv = scratch_v.shape[0]
    nq = x.shape[0] - nv
    for i in range(nv):
        scratch_v[i] = x[nq + i] * h + 0.5 * vdot[i] * h * h
    map_coordinates(kind, q_start, v_start, x[:nq], scratch_v, x_next, False)
    for i in range(nq):
        x_next[i] = x[i] + x_next[i]
    for i in range(nv):
        x_next[nq + i] = x[nq + i] + vdot[i] * h


@numba.njit(**_JIT)
def rest_lengths(x, xr, tau, at_reference, ws_ints, ws_reals, ws_out, ref_ints, ref_reals, ref_out, J, d, u, rows,
                 rest0, k_s, b_s, l_a00, c_a, strokes, stroke_rates, t_min, t_max, bilateral, rtol, rl_out,
                 tensions, N_buffer, scratch):
    """The CTC's steps 3-4 (see ``computed_torque``) at plant state x: the cable kinematics there (J_v into
    J), the undriven cables' law and the driven cables' lengths at the reference state xr
    (``at_reference``) or at x, the tension solve J_d^T t_d = -tau - J_u^T t_u (rows ``rows``), the
    rest lengths of the driven cables d for t_d (strokes and rates of the driven cables as given), the
    others at rest0; into ``rl_out`` (and t_d into ``tensions``). Returns (method code, residual, held,
    feasible, converged): ``converged`` False when the force law's inversion did not converge."""
    cable_kernel(x, ws_ints, ws_reals)
    cable_jacobian(ws_ints, ws_reals, J)
    o = ws_out
    if at_reference:
        cable_kernel(xr, ref_ints, ref_reals)
        o = ref_out
    n, nv = J.shape
    nr, nd = rows.shape[0], d.shape[0]
    A = np.empty((nr, nd))
    Q = np.empty(nr)
    for a in range(nr):
        row = rows[a]
        for b in range(nd):
            A[a, b] = J[d[b], row]
        s = 0.0
        for c in range(u.shape[0]):
            s += J[u[c], row] * o[nv + u[c]]
        Q[a] = -tau[row] - s
    code, _, residual, held, solved = tension_solve(A, Q, t_min, t_max, bilateral, rtol, tensions, N_buffer)
    lo, hi = (np.min(tensions), np.max(tensions)) if nd else (0.0, 0.0)
    tol = 1e-9 * max(1.0, abs(lo), abs(hi))
    feasible = held and solved and lo >= t_min - tol and hi <= t_max + tol
    L, L_dot = np.empty(nd), np.empty(nd)
    delta, delta_dot, out = np.empty(nd), np.empty(nd), np.empty(nd)
    for b in range(nd):
        L[b], L_dot[b] = o[nv + n + d[b]], o[nv + 2 * n + d[b]]
        delta[b], delta_dot[b] = strokes[d[b]], stroke_rates[d[b]]
    converged = rest_lengths_for_moving_tension(tensions, L, L_dot, k_s, b_s, l_a00, c_a, delta, delta_dot, 1e-15,
                                                50, out, scratch) >= 0
    rl_out[:] = rest0
    for b in range(nd):
        rl_out[d[b]] = out[b]
    return code, residual, held, feasible, converged


def check_joints(kind) -> None:
    """Raise ValueError when the plant has a joint the coordinate maps do not know (a quaternion)."""
    if np.any(np.asarray(kind) == QUATERNION_FLOATING):
        raise ValueError("computed-torque control: a quaternion floating joint is not supported (use the rpy "
                         "floating joint of tensdrake.diagrams.plant)")
