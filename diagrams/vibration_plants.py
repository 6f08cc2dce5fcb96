"""The chapter-8 vibration plants P_1 / P_2 at operating points, and their multi-OP assembly (P_a1, P_a2).

Signals (thesis Table 15):

=======  ====  =====================================================================================
w1       N     6 force/torque components on the top platform frame (world axes): Fx Fy Fz Tx Ty Tz
w2       m     6 displacement/rotation components of the base platform frame: x y z rx ry rz
u        m     6 piezo strokes of the mid cables 7-12 (positive lengthens the transducer; Table 15 calls
               u a contraction: its sign is the opposite, which no norm of the plant sees)
z1       m/s   velocity of the top platform frame origin
z2       rad/s angular velocity of the top platform
y        N     tensions of the active cables 7-12
=======  ====  =====================================================================================

P_1 has inputs [w1, w2, u] and outputs [z1, z2, y]; P_2 drops w2 (a fixed base). An operating point is
a pose of the reference trajectory held by the rest lengths of inverse statics (bilateral cables, as
the thesis): the structure is linearised at rest at that pose (``Linearize``). Where the motion
matters, ``hold="dynamics"`` takes the trajectory's velocity and acceleration too, with the rest
lengths of inverse dynamics, and linearises with ``FirstOrderTaylorApproximation``.

``length_rate_filter_c``: the author's linearisation models (``linderiv = 1``) pass every cable's length
rate through a filtered derivative c s / (s + c) (c = 1e4 rad/s) before the cable damping, so the plants
he tuned on carry one more real pole per cable; the simulation used plain derivatives. Here the cables'
damping force on the structure, b (dL/dt - d delta/dt), is split out of the linearisation (its stroke-rate
columns give it, since the force depends on the difference) and fed by a filter state rho' = c (dL/dt -
rho) per cable instead of dL/dt itself. Default None: the exact length rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.statics import null_space, rest_lengths_for_pose
from tensdrake.transforms import movable_base

from .inverse_dynamics import InverseDynamics
from .linearization import BASE_FILTER_TAU, BASE_NAMES, STROKE_RATE_FILTER_C, WRENCH_NAMES, LinearizationDiagram
from .trajectory_loads import reference_motion

VARIANTS = ("pa1", "pa2")


HOLDS = ("statics", "dynamics")


@dataclass
class OperatingPoint:
    """A state on the reference trajectory at which the chapter-8 plants are linearised
    (:func:`operating_point`).

    Args:
        time_s: the time along the reference trajectory, s (None: the model configuration).
        q: the pose's model coordinates (without the base).
        rest_lengths: the rest lengths that hold it, m.
        tensions: the cables' tensions there, N.
        hold: ``statics`` (at rest, held by inverse statics) or ``dynamics`` (moving, inverse dynamics).
        v: the model-order (Drake) velocities when moving, else None.
        vdot: and their accelerations.
    """
    time_s: float | None     # time along the reference trajectory (None: the model configuration)
    q: np.ndarray            # model coordinates of the pose (without the base)
    rest_lengths: np.ndarray
    tensions: np.ndarray
    hold: str = "statics"    # "statics": at rest, held by inverse statics; "dynamics": moving, inverse dynamics
    v: np.ndarray | None = None      # model-order (Drake) velocities when moving
    vdot: np.ndarray | None = None   # and accelerations

    @property
    def description(self) -> str:
        """How the operating point is held, in words."""
        if self.hold == "statics":
            return "pose of the reference trajectory at rest, held by inverse-statics rest lengths (bilateral cables)"
        return ("state of the reference trajectory (pose, velocity, acceleration), driven by the rest lengths of "
                "inverse dynamics (bilateral cables); linearised with FirstOrderTaylorApproximation")


def model_operating_point(model: Tensegrity) -> OperatingPoint:
    """The model configuration at rest, held by the model's own rest lengths: a prestressed structure's
    home (e.g. manipulator-prestressed, whose cables outnumber its coordinates: inverse statics would pick
    the least-norm tensions, not its prestress). ``vibration_plant`` checks that they hold it.

    Args:
        model: the structure (every cable with a rest length).

    Returns:
        The :class:`OperatingPoint` (tensions NaN where a cable gives no prestress).

    Raises:
        ModelError: a cable without rest length.
    """
    missing = [c.name for c in model.cables if c.rest_length is None]
    if missing:
        raise ModelError(f"{model.name}: cables {missing} have no rest length in the model; its home is held by "
                         f"inverse statics instead (hold 'statics')")
    tensions = np.array([np.nan if c.prestress is None else float(c.prestress) for c in model.cables])
    return OperatingPoint(None, Kinematics(model).q0.copy(), np.array([c.rest_length for c in model.cables], float),
                          tensions)


def operating_point(model: Tensegrity, time_s: float | None = None, motion=None, hold: str = "statics") -> OperatingPoint:
    """The pose at ``time_s`` on the reference trajectory (home when None) and the rest lengths that hold it.

    ``hold="statics"``: the structure at rest in that pose, tensions from inverse statics (quasi-static
    operating points). ``hold="dynamics"``: the structure moving as the trajectory does at that time;
    the tensions are those of inverse dynamics (M a + c - tau_g = -J_v^T t, unique for the ch. 8
    manipulator), and the rest lengths produce them including the cables' damping force.
    ``motion``: a :class:`tensdrake.trajectory.ReferenceMotion` to reuse (its poses are cached).

    Args:
        model: the structure.
        time_s: s, or None (home).
        motion: the motion to reuse, or None.
        hold: ``statics`` or ``dynamics``.

    Returns:
        The :class:`OperatingPoint`.

    Raises:
        ModelError: an unknown hold, ``dynamics`` without a time, or a pose the cables cannot hold.
    """
    if hold not in HOLDS:
        raise ModelError(f"operating point hold must be one of {HOLDS} (got {hold!r})")
    if time_s is None:
        q = Kinematics(model).q0
        if hold == "dynamics":
            raise ModelError("a moving operating point needs a time on the reference trajectory")
    else:
        motion = motion or reference_motion(model)
        q = motion.state(time_s).q
    if hold == "statics":
        L0, res = rest_lengths_for_pose(model, q, bilateral=True)
        return OperatingPoint(time_s, np.asarray(q, float), L0, res.tensions)
    return _dynamic_operating_point(model, float(time_s), motion)


def _dynamic_operating_point(model: Tensegrity, t: float, motion) -> OperatingPoint:
    inv = InverseDynamics(model)
    st = motion.state(t)            # q, q_dot (st.v), q_ddot (st.a) in model order; one-sided at t0
    v, vdot = inv.velocities(st.q, st.v, st.a)
    L0, tensions = inv.rest_lengths(st.q, v, vdot)
    return OperatingPoint(t, np.asarray(st.q, float), L0, tensions, "dynamics", v, vdot)


def plant_bodies(model: Tensegrity, body: str | None = None, base: str | None = None) -> tuple[str, str | None]:
    """(body, base) of a vibration plant: the body the disturbance w1 acts on and whose velocity is the
    performance output z (default: the platform on a free joint, the top: ``upper`` of the thesis's
    manipulator, ``top`` of the generated ones), and the base whose motion is w2 (default: the platform
    welded to the world, None without one: then no base excitation, plant pa2 only).

    Args:
        model: the structure.
        body: the disturbed body, or None.
        base: the moving base, or None.

    Returns:
        ``(body, base)``.

    Raises:
        ModelError: no such body, or no single free platform when ``body`` is None.
    """
    if body is None or body == "":
        free = [j.child for j in model.joints if j.kind == "free" and j.parent == "world"
                and j.child in {p.name for p in model.platforms}]
        if len(free) != 1:
            raise ModelError(f"{model.name}: {'no platform' if not free else 'several platforms'} on a free joint to "
                             f"take the disturbance and the performance output: name the body (one of "
                             f"{', '.join(model.bodies)})")
        body = free[0]
    elif body not in model.bodies:
        raise ModelError(f"{model.name}: no body {body!r} for the vibration plant (bodies: {', '.join(model.bodies)})")
    if base is None:
        welded = [j.child for j in model.joints if j.kind == "weld" and j.parent == "world"
                  and j.child in {p.name for p in model.platforms}]
        base = welded[0] if len(welded) == 1 else None
    return body, base


def vibration_plant(model: Tensegrity, op: OperatingPoint, variant: str = "pa1", body: str | None = None,
                    base: str | None = None, tau: float = BASE_FILTER_TAU,
                    stroke_rate_c: float = STROKE_RATE_FILTER_C, all_tensions: bool = False,
                    length_rate_filter_c: float | None = None) -> control.StateSpace:
    """P_1 (``pa1``: w1, w2, u -> z1, z2, y) or P_2 (``pa2``: w1, u -> z1, z2, y) at one operating point;
    ``body`` and ``base`` as :func:`plant_bodies` (default the top and the welded platform).
    ``all_tensions``: also the tension of every other cable, as outputs ``t_<cable>`` (neither
    performance nor measurement: the loop and its norms do not see them).
    ``length_rate_filter_c`` (rad/s): every cable's length rate through c s / (s + c) (module text).

    Args:
        model: the structure.
        op: the operating point.
        variant: ``pa1`` or ``pa2``.
        body: the disturbed body, or None (see :func:`plant_bodies`).
        base: the moving base, or None.
        tau: s, the base filter's time constant.
        stroke_rate_c: rad/s, the stroke-rate derivative's constant.
        all_tensions: also output every other cable's tension.
        length_rate_filter_c: rad/s, or None (the length rates unfiltered).

    Returns:
        The plant, a named ``control.StateSpace``.

    Raises:
        ModelError: an unknown variant, a bad filter constant, bad bodies, or rest lengths that do not
            hold the operating point.
    """
    if variant not in VARIANTS:
        raise ModelError(f"plant variant must be one of {VARIANTS} (got {variant!r})")
    filtered = length_rate_filter_c is not None
    if filtered and not (np.isfinite(length_rate_filter_c) and length_rate_filter_c > 0):
        raise ModelError(f"length-rate filter c must be a positive frequency in rad/s (got {length_rate_filter_c!r})")
    body, base = plant_bodies(model, body, base)
    if base is None:
        if variant == "pa1":
            raise ModelError(f"{model.name}: no platform welded to the world whose motion would be w2: use plant pa2 "
                             f"(a fixed base)")
        free_model = model
    else:
        free_model, freed = movable_base(model)
        if base not in model.bodies or model.joint_of(base).name not in freed:
            raise ModelError(f"{model.name}: base body {base!r} must be a platform welded to the world")
    n_c = len(model.cables)
    piezo = [i + 1 for i, c in enumerate(model.cables) if c.actuation == "piezo"]
    others = [k for k in range(1, n_c + 1) if k not in piezo] if all_tensions else []
    every = list(range(1, n_c + 1)) if filtered else None     # the filter needs every cable's rate columns
    ld = LinearizationDiagram(free_model, op.rest_lengths, body=body, bilateral=True, stroke_cables=every,
                              sensed_cables=every if filtered else (piezo + others if all_tensions else None))
    kin = ld.model_plant.kinematics
    nq = kin.nq
    bq = (np.array([i for i, n in enumerate(kin.q_names) if n.startswith(model.joint_of(base).name + ".")])
          if base is not None else np.zeros(0, int))
    sq = np.setdiff1d(np.arange(nq), bq)
    if len(bq) not in (0, 6) or len(op.q) != len(sq):
        raise ModelError(f"{model.name}: operating point has {len(op.q)} coordinates, expected {len(sq)}")
    q_full = kin.q0.copy()
    q_full[sq] = op.q
    v_full = None
    if op.hold == "dynamics":
        v_full = np.zeros(nq)
        v_full[sq] = op.v
    lin = ld.linearize(q_full, v_full, hold=bq)   # the base held at rest
    # base coordinates in model order are roll, pitch, yaw, x, y, z; the thesis's w2 is x y z rx ry rz
    to_w2 = np.array([3, 4, 5, 0, 1, 2]) if len(bq) else np.zeros(0, int)
    bq, bv = bq[to_w2], bq[to_w2]          # q and v of a free joint line up (rpy rates = w at zero angles)
    sv = sq
    A, B, C, D, M = lin.A, lin.B, lin.C, lin.D, lin.mass_matrix
    # the operating point must be what it claims: at rest, or accelerating as the trajectory does
    expected_vdot = np.zeros(nq)
    if op.hold == "dynamics":
        expected_vdot[sq] = op.vdot
    off = lin.f0[nq:] - expected_vdot
    # a ball-jointed strut spins under the motion's gyroscopic torque, which no cable takes (inverse
    # dynamics leaves it out): only the directions that move nodes are checked
    Zv = null_space(kin.node_jacobian(q_full) @ A[:nq, nq:])
    if Zv.shape[1]:
        off = off - Zv @ np.linalg.lstsq(Zv, off, rcond=None)[0]
    mismatch = np.abs(off).max()
    tolerance = 1e-6 * max(1.0, np.linalg.norm(model.gravity), np.abs(expected_vdot).max())
    if mismatch > tolerance:
        if op.hold == "dynamics":
            raise ModelError(f"{model.name}: the operating point's accelerations are off by {mismatch:.3g} (m/s^2 or "
                             f"rad/s^2) from the motion's (hold = dynamics, tolerance {tolerance:.3g}); check its rest lengths")
        raise ModelError(f"{model.name}: its rest lengths do not hold the operating point at rest: its largest "
                         f"generalised acceleration there is {mismatch:.3g} (m/s^2 or rad/s^2), above the {tolerance:.3g} a "
                         f"linearisation at an equilibrium needs; settle it first: `tensdrake settle STRUCTURE --out "
                         f"settled.yaml`, then use settled.yaml")
    Aq, Av = A[:nq], A[nq:]
    F = M @ Av                                   # generalised-force rows (nv x (nq + nv))
    FB = M @ B[nq:]
    Mss_inv = np.linalg.inv(M[np.ix_(sv, sv)])
    Msb = M[np.ix_(sv, bv)]
    cq = lambda idx: idx            # noqa: E731  column index of q block
    cv = lambda idx: nq + idx       # noqa: E731  column index of v block
    ns, nb = len(sq), len(bq)
    na = len(piezo)
    n_in = len(ld.stroke_cables)                                   # strokes of the diagram's inputs
    cs = 6 + np.array([ld.stroke_cables.index(k) for k in piezo])  # the piezo strokes' input columns
    cr = cs + n_in                                                 # and their rates'
    tensions = piezo + others                                      # the tensions given out, in order
    ty = 6 + np.array([ld.sensed_cables.index(k) for k in tensions])  # and their rows
    nf = n_c if filtered else 0
    # state: [q_s, v_s, p_b (nb), pdot_b (nb), r (na), rho (nf)] ; inputs: [w1 (6), w2 (nb), u (na)]
    nx = 2 * ns + 2 * nb + na + nf
    Ax = np.zeros((nx, nx))
    Bx = np.zeros((nx, 6 + nb + na))
    iqs, ivs = slice(0, ns), slice(ns, 2 * ns)
    ipb, ivb = slice(2 * ns, 2 * ns + nb), slice(2 * ns + nb, 2 * ns + 2 * nb)
    ir, irho = slice(2 * ns + 2 * nb, 2 * ns + 2 * nb + na), slice(2 * ns + 2 * nb + na, nx)
    iw1, iw2, iu = slice(0, 6), slice(6, 6 + nb), slice(6 + nb, 6 + nb + na)
    # base filter: p_ddot = (w2 - p - 2 tau p_dot) / tau^2  (critically damped, time constant tau)
    Ax[ipb, ivb] = np.eye(nb)
    Ax[ivb, ipb] = -np.eye(nb) / tau ** 2
    Ax[ivb, ivb] = -2.0 * np.eye(nb) / tau
    Bx[ivb, iw2] = np.eye(nb) / tau ** 2
    # stroke-rate filter: r_dot = c (delta - r), delta_dot ~ c (delta - r)
    Ax[ir, ir] = -stroke_rate_c * np.eye(na)
    Bx[ir, iu] = stroke_rate_c * np.eye(na)
    # kinematics of the structure: q_s_dot = A_qq q_s + A_qv v_s
    Ax[iqs, iqs] = Aq[np.ix_(sq, cq(sq))]
    Ax[iqs, ivs] = Aq[np.ix_(sq, cv(sv))]
    # dynamics: M_ss v_s_dot = F_s [q_s, q_b, v_s, v_b] + FB_s u_diag - M_sb p_ddot_b
    Fs = F[sv]
    pdd_x = np.zeros((nb, nx))                  # p_ddot_b as a function of the state ...
    pdd_x[:, ipb] = Ax[ivb, ipb]
    pdd_x[:, ivb] = Ax[ivb, ivb]
    pdd_u = Bx[ivb]                              # ... and of the inputs
    row = np.zeros((ns, nx))
    row[:, iqs] = Fs[:, cq(sq)]
    row[:, ipb] = Fs[:, cq(bq)]
    row[:, ivs] = Fs[:, cv(sv)]
    row[:, ivb] = Fs[:, cv(bv)]
    # diagram inputs: [wrench (6), strokes (n_in), stroke rates (n_in)]
    FBs = FB[sv]
    row[:, ir] += -stroke_rate_c * FBs[:, cr]
    rows_out = np.r_[0:6, ty]                  # [body velocity (6), the piezo cables' tensions, the others']
    Cy_, Dy_ = C[rows_out], D[rows_out]
    if filtered:
        # The tension depends on d delta/dt as on -dL/dt (damping b (dL/dt - d delta/dt)), so with
        # b_i = -dT_i/d(delta_dot_i): d(dL/dt) = J dv + H dq, J = dT/dv / b, and H = (dT/dq at v0 - dT/dq at
        # rest) / b (only the damping term of dT/dq depends on the velocity; H = 0 at rest)
        rates = slice(6 + n_in, 6 + 2 * n_in)
        b = -np.diag(D[6:6 + n_c, rates])
        J = C[6:6 + n_c, nq:] / b[:, None]                   # (cables, nv), model velocity order
        H = np.zeros((n_c, nq))
        if v_full is not None:
            H = (C[6:6 + n_c, :nq] - ld.linearize(q_full, None, hold=bq).C[6:6 + n_c, :nq]) / b[:, None]
        FBr = FB[:, rates]                                   # generalised force per unit stroke rate
        # the cables' damping force in the force rows is -FBr d(dL/dt); it acts on rho instead
        dq_, dv_ = -FBr @ H, -FBr @ J
        row[:, iqs] -= dq_[np.ix_(sv, sq)]
        row[:, ipb] -= dq_[np.ix_(sv, bq)]
        row[:, ivs] -= dv_[np.ix_(sv, sv)]
        row[:, ivb] -= dv_[np.ix_(sv, bv)]
        row[:, irho] = -FBr[sv]
        c = length_rate_filter_c                             # rho' = c (dL/dt - rho)
        Ax[irho, iqs], Ax[irho, ipb] = c * H[:, sq], c * H[:, bq]
        Ax[irho, ivs], Ax[irho, ivb] = c * J[:, sv], c * J[:, bv]
        Ax[irho, irho] = -c * np.eye(n_c)
        Cy_ = Cy_.copy()                                     # the tensions see b rho, not b dL/dt
        Cy_[6:, :nq] -= b[np.array(tensions) - 1][:, None] * H[np.array(tensions) - 1]
        Cy_[6:, nq:] = 0.0
    row -= Msb @ pdd_x
    rowu = np.zeros((ns, Bx.shape[1]))
    rowu[:, iw1] = FBs[:, 0:6]
    rowu[:, iu] = FBs[:, cs] + stroke_rate_c * FBs[:, cr]
    rowu -= Msb @ pdd_u
    Ax[ivs] = Mss_inv @ row
    Bx[ivs] = Mss_inv @ rowu
    # outputs [z1, z2, y] = C [q; v] + D [wrench, strokes, rates]
    ny = len(rows_out)
    Cx = np.zeros((ny, nx))
    Dx = np.zeros((ny, Bx.shape[1]))
    Cx[:, iqs], Cx[:, ipb] = Cy_[:, cq(sq)], Cy_[:, cq(bq)]
    Cx[:, ivs], Cx[:, ivb] = Cy_[:, cv(sv)], Cy_[:, cv(bv)]
    Cx[:, ir] = -stroke_rate_c * Dy_[:, cr]
    if filtered:
        Cx[6:, irho] = b[np.array(tensions) - 1][:, None] * np.eye(n_c)[np.array(tensions) - 1]
    Dx[:, iw1] = Dy_[:, 0:6]
    Dx[:, iu] = Dy_[:, cs] + stroke_rate_c * Dy_[:, cr]

    names = [c.name for c in model.cables]
    u_names = [f"u_{names[k - 1]}" for k in piezo]
    inputs = [f"w1_{w}" for w in WRENCH_NAMES] + [f"w2_{w}" for w in BASE_NAMES][:nb] + u_names
    outputs = ["z1_vx", "z1_vy", "z1_vz", "z2_wx", "z2_wy", "z2_wz"] + [f"y_{names[k - 1]}" for k in piezo] + [
        f"t_{names[k - 1]}" for k in others]
    states = ([f"q_{n}" for n in np.array(kin.q_names)[sq]] + [f"v_{n}" for n in np.array(kin.q_names)[sq]]
              + [f"base_{w}" for w in BASE_NAMES][:nb] + [f"base_rate_{w}" for w in BASE_NAMES][:nb]
              + [f"stroke_filter_{names[k - 1]}" for k in piezo]
              + ([f"length_rate_filter_{n}" for n in names] if filtered else []))
    if variant == "pa2":  # fixed base: drop w2 and the base filter states (then unreachable)
        keep_x = np.r_[0:2 * ns, 2 * ns + 2 * nb:nx]
        keep_u = np.r_[0:6, 6 + nb:6 + nb + na]
        Ax, Bx, Cx = Ax[np.ix_(keep_x, keep_x)], Bx[np.ix_(keep_x, keep_u)], Cx[:, keep_x]
        Dx = Dx[:, keep_u]
        inputs = [inputs[i] for i in keep_u]
        states = [states[i] for i in keep_x]
    u_cols = [i for i, n in enumerate(inputs) if n.startswith("u_")]
    y_rows = [i for i, n in enumerate(outputs) if n.startswith("y_")]
    Ax, Bx, Cx, states = _without_still_directions(model, kin, sq, q_full, Aq[np.ix_(sq, cv(sv))], M[np.ix_(sv, sv)],
                                                   Ax, Bx, Cx, states, u_cols, y_rows)
    return control.ss(Ax, Bx, Cx, Dx, inputs=inputs, outputs=outputs, states=states,
                      name=f"P_{variant[-1]}" + ("" if op.time_s is None else f"_t{round(op.time_s * 1000)}ms"))


def _without_still_directions(model, kin, sq, q_full, N, M, A, B, C, states, u_cols, y_rows):
    """The plant without the directions that move no node (a ball-jointed strut spinning about its own
    axis): no cable acts on them and no output sees them, but each is a double pole at s = 0 (zero
    stiffness) that a stability check would count. The state is changed to [kept; spin] coordinates
    (q: the spins and their complement; v: the spins and their M-orthogonal complement) and the spin
    part dropped when it neither acts on the rest nor reaches an output, or nothing drives it (to 1e-6
    relative), else the plant is returned as it is."""
    ns = len(sq)
    Jn = kin.node_jacobian(q_full)[:, sq]
    Zv = null_space(Jn @ N)
    if Zv.shape[1] == 0:
        return A, B, C, states
    Zq = N @ Zv
    Zq = np.linalg.qr(Zq)[0]
    Pq = null_space(Zq.T)
    Pv = null_space(Zv.T @ M)
    nx = A.shape[0]
    T = np.eye(nx)
    T[:ns, :ns] = np.c_[Pq, Zq]
    T[ns:2 * ns, ns:2 * ns] = np.c_[Pv, Zv]
    Ti = np.linalg.inv(T)
    At, Bt, Ct = Ti @ A @ T, Ti @ B, C @ T
    k = Pq.shape[1]
    drop = np.r_[k:ns, ns + k:2 * ns]
    keep = np.setdiff1d(np.arange(nx), drop)
    # dropped when, to round-off (1e-6 relative; the mass matrix couples them ~1e-8), what is dropped
    # neither acts on what is kept nor is acted on by it, and neither the piezo strokes u reach it nor the
    # sensed tensions y see it: the loops cannot touch it. A disturbance torque about the performance
    # body's own axis would spin it freely (a pole at 0 on the w -> z channel), which no control changes:
    # it is left out with the spin, and said (the dropped states' names)
    rel = lambda X, ref: np.abs(X).max() / max(np.abs(ref).max(), 1e-300) if X.size else 0.0   # noqa: E731
    hidden = max(rel(At[np.ix_(keep, drop)], At), rel(Ct[:, drop], C))       # acts on nothing, seen by nothing
    apart = max(rel(At[np.ix_(keep, drop)], At), rel(At[np.ix_(drop, keep)], At),
                rel(Bt[np.ix_(drop, u_cols)], B), rel(Ct[np.ix_(y_rows, drop)], C))   # out of the loops' reach
    if min(hidden, apart) > 1e-6:
        return A, B, C, states
    names = [f"q_moving{i}" for i in range(k)] + [f"v_moving{i}" for i in range(k)] + list(states[2 * ns:])
    return At[np.ix_(keep, keep)], Bt[keep], Ct[:, keep], names


def assemble(plants: list[control.StateSpace]) -> control.StateSpace:
    """Multi-OP plant (Figure 58): the operating points side by side (block diagonal), signals suffixed.

    Args:
        plants: the operating points' plants.

    Returns:
        The assembly, signals named ``<signal>#<k>``.
    """
    A = scipy.linalg.block_diag(*[np.asarray(p.A) for p in plants])
    B = scipy.linalg.block_diag(*[np.asarray(p.B) for p in plants])
    C = scipy.linalg.block_diag(*[np.asarray(p.C) for p in plants])
    D = scipy.linalg.block_diag(*[np.asarray(p.D) for p in plants])
    tag = lambda names, k: [f"{n}#{k + 1}" for n in names]  # noqa: E731
    return control.ss(A, B, C, D, inputs=sum((tag(p.input_labels, k) for k, p in enumerate(plants)), []),
                      outputs=sum((tag(p.output_labels, k) for k, p in enumerate(plants)), []),
                      states=sum((tag(p.state_labels, k) for k, p in enumerate(plants)), []), name="P_a")


def disturbance_channels(sys: control.StateSpace) -> control.StateSpace:
    """The w -> z part (disturbances to performance outputs) of a P or P_a.

    Args:
        sys: the plant.

    Returns:
        The ``control.StateSpace`` w -> z.
    """
    ins = [i for i, n in enumerate(sys.input_labels) if n.startswith("w")]
    outs = [i for i, n in enumerate(sys.output_labels) if n.startswith("z")]
    return control.ss(np.asarray(sys.A), np.asarray(sys.B)[:, ins], np.asarray(sys.C)[outs],
                      np.asarray(sys.D)[np.ix_(outs, ins)],
                      inputs=[sys.input_labels[i] for i in ins], outputs=[sys.output_labels[i] for i in outs])


def hinf(sys: control.StateSpace) -> tuple[float, float]:
    """H-infinity norm (dB) and the frequency of its peak (Hz) of a stable system.

    Args:
        sys: a stable ``control.StateSpace``.

    Returns:
        ``(norm_dB, peak_Hz)``.

    Raises:
        ModelError: an unstable or marginal system.
    """
    poles = np.linalg.eigvals(np.asarray(sys.A))
    if np.any(poles.real >= 0):
        raise ModelError(f"H-infinity norm of an unstable or marginal system (max Re(pole) = {poles.real.max():.3g})")
    gpeak, fpeak = control.linfnorm(sys)
    return float(20.0 * np.log10(gpeak)), float(fpeak / (2.0 * np.pi))
