"""Drake linearisation and the chapter-8 plants, against independent formulations."""

from dataclasses import replace

import control
import numpy as np
import pytest
import scipy.linalg

from tensdrake import cable_law, catalog, modal
from tensdrake.control.lti import FrequencyResponse
from tensdrake.diagrams.inverse_dynamics import InverseDynamics
from tensdrake.diagrams.linearization import LinearizationDiagram, second_order_model
from tensdrake.diagrams.vibration_plants import assemble, disturbance_channels, hinf, operating_point, vibration_plant
from tensdrake.kinematics import Kinematics
from tensdrake.trajectory import ReferenceMotion
from tensdrake.transforms import movable_base

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


@pytest.fixture(scope="module")
def manip():
    m = catalog.load("manipulator")
    return m, operating_point(m)


@pytest.fixture(scope="module")
def plants(manip):
    m, op = manip
    return vibration_plant(m, op, "pa1"), vibration_plant(m, op, "pa2")


def test_home_is_a_static_equilibrium(manip):
    m, op = manip
    ld = LinearizationDiagram(m, op.rest_lengths, "upper")
    lin = ld.linearize(Kinematics(m).q0)
    # the inverse-statics rest lengths hold the pose: accelerations ~ 0 (gravity is ~ 10 m/s^2)
    assert np.abs(lin.f0).max() < 1e-6
    ss = lin.to_statespace()
    assert ss.nstates == 36 and ss.input_labels[:3] == ["upper_Fx", "upper_Fy", "upper_Fz"]
    assert ss.output_labels[-1] == "F_C12" and ss.state_labels[0] == "q_top_roll"


def test_linearisation_matches_finite_differences(manip):
    """A, B, C, D vs central differences of the diagram's own derivatives and outputs (1e-6 relative)."""
    m, op = manip
    ld = LinearizationDiagram(m, op.rest_lengths, "upper")
    mp = ld.model_plant
    q0 = Kinematics(m).q0
    lin = ld.linearize(q0)
    nq = len(q0)

    def f(x, u):
        ctx = ld.context_at(x[:nq], x[nq:])
        ld.diagram.get_input_port(0).FixValue(ctx, u)
        perm = np.concatenate([mp.q_index, nq + mp.v_index])
        xdot = ld.diagram.EvalTimeDerivatives(ctx).CopyToVector()[perm]
        return xdot, ld.diagram.get_output_port(0).Eval(ctx)

    x0 = np.concatenate([q0, np.zeros(nq)])
    u0 = np.zeros(ld.diagram.get_input_port(0).size())
    h = 1e-6
    A_fd = np.array([(f(x0 + h * e, u0)[0] - f(x0 - h * e, u0)[0]) / (2 * h) for e in np.eye(2 * nq)]).T
    C_fd = np.array([(f(x0 + h * e, u0)[1] - f(x0 - h * e, u0)[1]) / (2 * h) for e in np.eye(2 * nq)]).T
    hu = np.where(np.arange(u0.size) < 6, 1e-3, 1e-9)  # N for the wrench, m for strokes
    B_fd = np.array([(f(x0, u0 + hh * e)[0] - f(x0, u0 - hh * e)[0]) / (2 * hh) for hh, e in zip(hu, np.eye(u0.size))]).T
    for X, X_fd in ((lin.A, A_fd), (lin.C, C_fd), (lin.B, B_fd)):
        scale = np.abs(X).max()
        assert np.abs(X - X_fd).max() < 1e-6 * scale


def test_fixed_base_linearisation_equals_base_elimination(manip, plants):
    """P_2 (base removed from a free-base linearisation) vs a direct fixed-base linearisation."""
    m, op = manip
    _, P2 = plants
    ld = LinearizationDiagram(m, op.rest_lengths, "upper")   # the catalog model: base welded
    lin = ld.linearize(Kinematics(m).q0)
    na = 6
    c = 1e4
    # direct model: inputs [wrench, strokes, rates]; close the rate input with the same filter
    direct = control.ss(lin.A, lin.B, lin.C, lin.D)
    filt = control.ss(-c * np.eye(na), c * np.eye(na), -c * np.eye(na), c * np.eye(na))  # delta -> delta_dot
    for w in (2 * np.pi * 5.0, 2 * np.pi * 150.0, 2 * np.pi * 800.0):
        Gd = direct(1j * w)
        Gf = filt(1j * w)
        G_direct = np.hstack([Gd[:, :6], Gd[:, 6:12] + Gd[:, 12:18] @ Gf])
        G_p2 = P2(1j * w)
        assert np.abs(G_p2 - G_direct).max() < 1e-6 * np.abs(G_direct).max()
    # and the structural poles agree
    ev_d = np.linalg.eigvals(lin.A)
    ev_p = np.linalg.eigvals(np.asarray(P2.A))
    ev_p = ev_p[np.abs(ev_p + c) > 1.0]
    assert len(ev_p) == len(ev_d)
    # each pole of one has its twin in the other (matching, not sorting: symmetric modes repeat)
    gap = np.abs(ev_p[:, None] - ev_d[None, :]).min(axis=1)
    assert np.all(gap <= 1e-7 * np.abs(ev_p) + 1e-6)


def test_base_excitation_moves_the_structure_rigidly_at_low_frequency(plants):
    """Well below the first mode the structure follows the base: z = j w (rigid-body kinematics) x w2."""
    P1, _ = plants
    w = 2 * np.pi * 0.5
    G = P1(1j * w)
    jw = 1j * w / (1 + 1j * w * 1e-3) ** 2   # the thesis's 2nd-order input filter, tau = 1 ms
    i = {n: k for k, n in enumerate(P1.input_labels)}
    o = {n: k for k, n in enumerate(P1.output_labels)}
    # translation of the base: top platform velocity j w in the same direction
    for ax in "xyz":
        assert G[o[f"z1_v{ax}"], i[f"w2_{ax}"]] == pytest.approx(jw, rel=1e-3)
    # rotation about x through the base origin: top frame at z = 0.5 m moves with v_y = -0.5 w_x
    assert G[o["z2_wx"], i["w2_rx"]] == pytest.approx(jw, rel=1e-3)
    assert G[o["z1_vy"], i["w2_rx"]] == pytest.approx(-0.5 * jw, rel=1e-3)
    # the tensions change only by the quasi-static inertial load of the accelerating structure: ~ w^2
    G2 = P1(2j * w)
    ratio = abs(G2[o["y_C7"], i["w2_x"]]) / abs(G[o["y_C7"], i["w2_x"]])
    assert ratio == pytest.approx(4.0, rel=1e-2)


def test_stroke_feedthrough_is_the_series_law(manip, plants):
    """Above the structure's modes a stroke acts on a blocked cable: y = -k delta - c_f b_s/l_c0 delta
    (elastic eq. 9.29 with the series stiffness 9.28, damping 9.39 through the rate filter c_f).
    Positive stroke lowers tension."""
    m, op = manip
    _, P2 = plants
    i, o = P2.input_labels.index("u_C7"), P2.output_labels.index("y_C7")
    c7 = m.cables[6]
    l_c0 = op.rest_lengths[6] - c7.piezo.rest_length
    k = c7.specific_stiffness / (l_c0 + c7.specific_stiffness / c7.piezo.stiffness)
    expected = -(k + 1e4 * c7.specific_damping / l_c0)
    assert np.asarray(P2.D)[o, i] == pytest.approx(expected, rel=1e-9)
    assert expected < 0
    # at DC the statically determinate manipulator (no self-stress) just moves: tension ~ unchanged
    assert abs(P2(1e-3j)[o, i]) < 1e-4 * k


def test_iff_open_loop_interlaces_poles_and_zeros(manip):
    """Figure 26: collocated stroke -> force of one active cable of the undamped structure: the zeros
    and poles alternate on the imaginary axis, starting with a zero."""
    m, op = manip
    undamped = replace(m, cables=tuple(replace(c, specific_damping=0.0) for c in m.cables))
    P2 = vibration_plant(undamped, op, "pa2")
    i, o = P2.input_labels.index("u_C7"), P2.output_labels.index("y_C7")
    siso = control.ss(P2.A, np.asarray(P2.B)[:, [i]], np.asarray(P2.C)[[o]], np.asarray(P2.D)[[o]][:, [i]])
    poles = np.linalg.eigvals(np.asarray(siso.A))
    zeros = control.zeros(siso)
    osc = poles[np.abs(poles.imag) > 1.0]          # (real poles at -c_f: the stroke-rate filter)
    assert np.abs(osc.real).max() < 1e-6 * np.abs(osc).max()   # undamped: on the imaginary axis
    p = list(np.sort(osc.imag[osc.imag > 0]))
    # one of each zero pair (+-j w, or +-w when the structure without the cable is unstable)
    upper = (zeros.imag > 1e-9) | ((np.abs(zeros.imag) <= 1e-9) & (zeros.real > 0))
    z = list(np.sort(np.abs(zeros[upper])))
    # a repeated (symmetric) mode is seen once by one cable: the other copy cancels with a zero; drop
    # those exact pairs, and the filter's cancelled real poles
    for f in list(p):
        hit = [k for k, g in enumerate(z) if abs(g - f) < 1e-6 * f]
        if hit:
            p.remove(f)
            z.pop(hit[0])
    z = [g for g in z if abs(g - 1e4) > 1e-3]
    merged = "".join(k for _, k in sorted([(f, "z") for f in z] + [(f, "p") for f in p]))
    assert merged == "zp" * len(p), merged


def test_multi_op_assembly_and_hinf(plants):
    P1, P2 = plants
    Pa = assemble([P2, P2])
    assert Pa.nstates == 2 * P2.nstates and Pa.ninputs == 2 * P2.ninputs
    # the block-diagonal norm equals the largest OP norm
    assert hinf(disturbance_channels(Pa))[0] == pytest.approx(hinf(disturbance_channels(P2))[0], abs=1e-6)
    # the base channel dominates: P_a1 far above P_a2 (thesis: 91 dB vs 14.6 dB)
    assert hinf(disturbance_channels(P1))[0] > hinf(disturbance_channels(P2))[0] + 40


def test_bad_variant(manip):
    m, op = manip
    with pytest.raises(Exception, match="variant must be one of"):
        vibration_plant(m, op, "pa3")
    assert movable_base(catalog.load("tower"))[1] == []


def test_inverse_dynamics_at_rest_is_inverse_statics(manip):
    """Drake's inverse dynamics (v = 0, v_dot = 0) vs the numpy generalised-coordinate statics."""
    m, op = manip
    inv = InverseDynamics(m)
    q0 = Kinematics(m).q0
    t = inv.tensions(q0, np.zeros(18), np.zeros(18))
    assert np.allclose(t, op.tensions, rtol=1e-9, atol=1e-9)
    L0, t2 = inv.rest_lengths(q0, np.zeros(18), np.zeros(18))
    assert np.allclose(L0, op.rest_lengths, rtol=1e-12)


def test_moving_operating_point_reproduces_the_trajectory_acceleration(manip):
    """At T/4 the rest lengths of inverse dynamics make Drake's forward dynamics accelerate exactly as
    the reference trajectory does (vibration_plant checks this, and would raise otherwise)."""
    m, _ = manip
    op = operating_point(m, 0.75, hold="dynamics")
    assert np.linalg.norm(op.v) > 0.1 and np.linalg.norm(op.vdot) > 1.0
    P = vibration_plant(m, op, "pa2")   # raises if the accelerations disagree
    assert P.nstates == 42
    # the rest lengths give the inverse-dynamics tensions including the damping of moving cables
    ld = LinearizationDiagram(m, op.rest_lengths, "upper")
    ctx = ld.context_at(op.q, op.v)
    t = ld.cables.GetOutputPort("tensions").Eval(ld.cables.GetMyContextFromRoot(ctx))
    assert np.allclose(t, op.tensions, rtol=1e-9, atol=1e-9)


def test_modal_tools_serve_the_drake_model_too(manip):
    """tensdrake.modal on Drake's (M, K): the poles are the Drake modes, and the transmission zeros of
    eq. 3.17 (the structure with cable C7's stiffness removed) are the zeros of Drake's undamped IFF
    loop stroke_7 -> F_7 (two formulations of the same zeros)."""
    m, op = manip
    undamped = replace(m, cables=tuple(replace(c, specific_damping=0.0) for c in m.cables))
    q0 = Kinematics(m).q0
    ld = LinearizationDiagram(undamped, op.rest_lengths, "upper", stroke_cables=[7], sensed_cables=[7])
    lin = ld.linearize(q0)
    M, K, _ = second_order_model(lin)
    assert np.abs(K - K.T).max() < 1e-9 * np.abs(K).max()      # conservative at rest: symmetric
    K = 0.5 * (K + K.T)
    k_s, _, l_a00, c_a = cable_law.cable_parameters(m)
    k7 = cable_law.series_stiffness(op.rest_lengths[6], k_s[6], l_a00[6], c_a[6])
    J7 = InverseDynamics(m).velocity_jacobian(q0)[6]
    K_a = k7 * np.outer(J7, J7)
    poles = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True))
    drake = np.sort(np.abs(np.linalg.eigvals(lin.A)[np.linalg.eigvals(lin.A).imag > 1.0]))
    assert np.allclose(poles, drake, rtol=1e-8)
    zeros_fem_style = modal.transmission_zeros(K, M, K_a)
    # Drake's loop: inputs [wrench (6), stroke, stroke rate], outputs [velocity (6), F_7]
    siso = control.ss(lin.A, lin.B[:, [6]], lin.C[[6]], lin.D[[6]][:, [6]])
    z = control.zeros(siso)
    z = np.sort(np.abs(z[(z.imag > 1.0)]))
    for w in zeros_fem_style:
        assert np.abs(z - w).min() < 1e-6 * w
    # nu_i: strain-energy fraction of C7 in each mode, between 0 and 1
    nu = modal.strain_energy_fractions(K_a, K, scipy.linalg.eigh(K, M)[1])
    assert np.all((nu >= -1e-12) & (nu <= 1.0))


def test_filtered_length_rates_are_the_authors_linearisation_plants(manip):
    """``length_rate_filter_c`` (the author's linderiv = 1): every cable's damping acts on c s / (s + c) of
    its length. Independent truths: the length-rate Jacobian the plant splits out of Drake's
    linearisation equals tensdrake.kinematics' cable Jacobian times dq/dt = N v (1e-8 relative: two
    formulations of the same geometry); with c = 1e9 the plant is the exact-rate one (the filter's lag,
    1e-9 s, moves sigma by < 1e-4 up to 3e4 rad/s); with c = 1e4 it carries 18 real poles between -5.6e3 and
    -1e4 rad/s, as the author's stored plants do."""
    m, home = manip
    moving = operating_point(m, 1.0, ReferenceMotion(m), "dynamics")
    omega = np.logspace(0, 4.5, 25)
    for op in (home, moving):
        exact = vibration_plant(m, op, "pa1")
        near = vibration_plant(m, op, "pa1", length_rate_filter_c=1e9)
        sig = [FrequencyResponse(*(np.asarray(x) for x in (P.A, P.B, P.C, P.D))).sigma_max(omega) for P in (exact, near)]
        assert np.max(np.abs(sig[1] / sig[0] - 1)) < 1e-4
        f = vibration_plant(m, op, "pa1", length_rate_filter_c=1e4)
        assert f.nstates == exact.nstates + 18 and f.state_labels[-1] == "length_rate_filter_C18"
        p = np.linalg.eigvals(np.asarray(f.A))
        fast = np.sort(p[(np.abs(p.imag) < 1e-6) & (p.real < -3000)].real)
        p0 = np.linalg.eigvals(np.asarray(exact.A))
        fast0 = p0[(np.abs(p0.imag) < 1e-6) & (p0.real < -3000)]
        assert len(fast) - len(fast0) == 18 and fast.min() >= -1e4 * (1 + 1e-9) and fast.max() < -5.6e3
    # the Jacobian against the kinematics, at the moving point
    free, _ = movable_base(m)
    n = len(m.cables)
    ld = LinearizationDiagram(free, moving.rest_lengths, "upper", stroke_cables=list(range(1, n + 1)),
                              sensed_cables=list(range(1, n + 1)))
    kin = ld.model_plant.kinematics
    base = [i for i, q in enumerate(kin.q_names) if q.startswith(m.joint_of("lower").name + ".")]
    struct = np.setdiff1d(np.arange(kin.nq), base)
    q, v = kin.q0.copy(), np.zeros(kin.nq)
    q[struct], v[struct] = moving.q, moving.v
    lin = ld.linearize(q, v, hold=base)
    nq = kin.nq
    b = -np.diag(lin.D[6:6 + n, 6 + n:6 + 2 * n])
    J = lin.C[6:6 + n, nq:] / b[:, None]
    N = lin.A[:nq, nq:]
    truth = Kinematics(free).cable_jacobian(q) @ N
    assert np.abs(J - truth).max() < 1e-8 * np.abs(truth).max()
