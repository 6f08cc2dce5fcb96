"""The computed-torque controller's cheap per-sample paths against independent truths: the compiled
cable Jacobian vs Drake's point Jacobians on every catalog structure, and the exact tension QP vs a
Clarabel program."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable, MultibodyForces
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions
from pydrake.systems.analysis import Simulator
from scipy.optimize import nnls as scipy_nnls

from tensdrake import allocation, cable_law, catalog, ctc_kernels
from tensdrake.allocation_kernels import nnls
from tensdrake.diagrams import scenario, station
from tensdrake.systems.cables import joint_tree
from tensdrake.systems.controllers.computed_torque import CableJacobian
from tensdrake.tree_kernels import (
    CableWorkspace,
    _cable_jacobian_py,
    _rest_lengths_for_moving_tension_py,
    cable_kernel,
    rest_lengths_for_moving_tension,
)
from test_cable_paths import STRUCTURES, setup

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def drake_cable_jacobian(plant, context, att):
    """(L, L_dot, J) from Drake's point positions and translational-velocity Jacobians of the ends."""
    world, nv = plant.world_frame(), plant.num_velocities()
    ends = []
    for body, p in ((att.body_a, att.p_a), (att.body_b, att.p_b)):
        X, J = np.zeros((len(body), 3)), np.zeros((len(body), 3, nv))
        for i, (b, pt) in enumerate(zip(body, p)):
            if b == 0:
                X[i] = pt
                continue
            frame = plant.get_body(BodyIndex(int(b))).body_frame()
            X[i] = plant.CalcPointsPositions(context, frame, pt[:, None], world)[:, 0]
            J[i] = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, frame, pt[:, None],
                                                           world, world)
        ends.append((X, J))
    (Xa, Ja), (Xb, Jb) = ends
    d = Xb - Xa
    L = np.linalg.norm(d, axis=1)
    Jv = np.einsum("ij,ijk->ik", d / L[:, None], Jb - Ja)
    return L, Jv @ plant.GetVelocities(context), Jv


@pytest.mark.parametrize("name", STRUCTURES)
def test_compiled_cable_jacobian_matches_drake(name):
    """L, L_dot and J = dL/dv of the compiled kernels vs Drake's point Jacobians at a random state, 1e-13
    of the largest entry (m, m/s and m/rad of order 1; two orders of summation); the pure-Python twin of
    the kernel equal to it; and -J^T t equal to the cable kernel's own generalised forces for its
    tensions (the same kinematics, the virtual-work transpose), 1e-12."""
    diagram, plant, pc, mp, model, strokes, rates = setup(name, bilateral=True, seed=2)
    att, x = mp.attachments, plant.GetPositionsAndVelocities(pc)
    L_ref, Ld_ref, J_ref = drake_cable_jacobian(plant, pc, att)
    jac = CableJacobian(plant, att, cable_law.cable_parameters(model))
    L, Ld, J = (np.array(a) for a in jac.at(x))
    for got, ref in ((L, L_ref), (Ld, Ld_ref), (J, J_ref)):
        assert np.abs(got - ref).max() <= 1e-13 * max(np.abs(ref).max(), 1.0)
    assert np.array_equal(np.array(jac(pc, x[plant.num_positions():])[2]), J)   # the context-style call
    ws = CableWorkspace(joint_tree(plant), att.body_a, att.p_a, att.body_b, att.p_b,
                        cable_law.cable_parameters(model), 0.99 * L, True)
    cable_kernel(x, ws.ints, ws.reals)
    J_py = np.zeros_like(J)
    _cable_jacobian_py(ws.ints, ws.reals, J_py)
    assert np.abs(J_py - J).max() <= 1e-15 * np.abs(J).max()
    nv, n = plant.num_velocities(), len(L)
    tau, t = ws.out[:nv], ws.out[nv:nv + n]
    assert np.abs(t).max() > 0 and np.abs(-J.T @ t - tau).max() <= 1e-12 * np.abs(tau).max()


def clarabel_qp(t_p, N, t_min, t_max):
    """The oracle: min ||t_p + N a||^2 within the bounds as a Drake program, Clarabel at 1e-10."""
    nc, s = N.shape
    prog = MathematicalProgram()
    a = prog.NewContinuousVariables(s, "a")
    prog.AddQuadraticCost(2.0 * np.eye(s), 2.0 * N.T @ t_p, a, is_convex=True)
    prog.AddLinearConstraint(N, np.full(nc, t_min) - t_p, np.full(nc, t_max) - t_p, a)
    opts = SolverOptions()
    for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        opts.SetOption(ClarabelSolver.id(), key, 1e-10)
    res = ClarabelSolver().Solve(prog, None, opts)
    return (t_p + N @ res.GetSolution(a)) if res.is_success() else None


@pytest.mark.parametrize("seed", range(12))
def test_exact_tension_qp_equals_a_clarabel_program(seed):
    """23 cables, 24 rows of rank 17-21 (2-6 self-stress states), loads that need the bounds (t_p violates them):
    the least-distance solve meets the bounds exactly (1e-9 N), its norm is not above Clarabel's (1e-9
    relative), and the tensions agree to Clarabel's tolerance (1e-6 relative; measured <= 1.3e-7 over
    300 seeds, where the interior-point answer sits 6e-11 N inside an active bound)."""
    rng = np.random.default_rng(seed)
    nc, s = 23, 2 + seed % 5
    A = rng.normal(size=(24, nc - s)) @ rng.normal(size=(nc - s, nc))
    t_true = rng.uniform(20.0, 60.0, size=nc)
    Q = A @ t_true
    t_p, N = allocation.decompose(A, Q)
    # bounds that t_true meets and the minimum-norm tensions do not
    t_min = 0.5 * (t_p.min() + t_true.min())
    t_max = np.inf if seed % 2 else t_true.max() + 1.0
    assert N.shape[1] == s and t_p.min() < t_min <= t_true.min()
    a = allocation.allocate(A, Q, t_min=t_min, t_max=t_max)
    ref = clarabel_qp(t_p, N, t_min, t_max)
    assert a.feasible and a.method == "qp" and ref is not None
    t = a.tensions
    assert t.min() >= t_min - 1e-9 and t.max() <= t_max + 1e-9
    assert np.abs(A @ t - Q).max() <= 1e-9 * np.abs(Q).max()
    assert t @ t <= ref @ ref * (1 + 1e-9)
    assert np.abs(t - ref).max() <= 1e-6 * np.abs(ref).max()


def test_exact_tension_qp_reports_bounds_no_self_stress_meets():
    """A bound no self-stress reaches (t_max below what the load needs): no solution, as the program
    says too, and the allocation names the infeasibility."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(18, 20)) @ rng.normal(size=(20, 23))
    Q = A @ rng.uniform(20.0, 60.0, size=23)
    t_p, N = allocation.decompose(A, Q)
    assert allocation._bounded_qp(t_p, N, 10.0, 11.0) is None and clarabel_qp(t_p, N, 10.0, 11.0) is None
    assert not allocation.allocate(A, Q, t_min=10.0, t_max=11.0).feasible


def test_compiled_rest_length_inversion_is_the_cable_law_bit_for_bit():
    """The compiled transcription of cable_law.rest_length_for_moving_tension (what a CTC sample calls)
    returns the law's numbers exactly, for spool and piezo cables, tensions of both signs, moving cables
    and strokes; and reports non-convergence instead of returning."""
    k_s, b_s, l_a00, c_a = cable_law.cable_parameters(catalog.load("manipulator"))
    rng = np.random.default_rng(4)
    n = len(k_s)
    out, scratch = np.empty(n), np.empty(n)
    for _ in range(200):
        F, L, L_dot = rng.uniform(-300, 300, n), rng.uniform(0.3, 0.5, n), rng.uniform(-0.5, 0.5, n)
        piezo = l_a00 > 0
        delta = np.where(piezo, rng.uniform(-6e-5, 6e-5, n), 0.0)
        delta_dot = np.where(piezo, rng.uniform(-1e-2, 1e-2, n), 0.0)
        ref = cable_law.rest_length_for_moving_tension(F, L, L_dot, k_s, b_s, l_a00, c_a, delta, delta_dot)
        for kernel in (rest_lengths_for_moving_tension, _rest_lengths_for_moving_tension_py):
            assert kernel(F, L, L_dot, k_s, b_s, l_a00, c_a, delta, delta_dot, 1e-15, 50, out, scratch) > 0
            assert np.array_equal(out, ref)
    assert rest_lengths_for_moving_tension(F, L, L_dot, k_s, b_s, l_a00, c_a, delta, delta_dot, 1e-15, 1,
                                           out, scratch) == -1


@pytest.mark.parametrize("name", STRUCTURES)
def test_compiled_coordinate_maps_are_drakes(name):
    """N(q) and N(q)^-1 of the compiled CTC (rpy ball and floating joints, universal, revolute, prismatic)
    against MultibodyPlant.MapVelocityToQDot / MapQDotToVelocity at a random state with random rates:
    1e-14 of the largest entry (the same trigonometry, another order of operations)."""
    diagram, plant, pc, mp, model, strokes, rates = setup(name, bilateral=True, seed=3)
    tree = joint_tree(plant)
    q, nv = plant.GetPositions(pc), plant.num_velocities()
    rng = np.random.default_rng(7)
    a_v, a_q = rng.normal(size=nv), rng.normal(size=plant.num_positions())
    to_q, to_v = np.zeros(len(q)), np.zeros(nv)
    ctc_kernels.map_coordinates(tree.kind, tree.q_start, tree.v_start, q, a_v, to_q, False)
    ctc_kernels.map_coordinates(tree.kind, tree.q_start, tree.v_start, q, a_q, to_v, True)
    for got, ref in ((to_q, plant.MapVelocityToQDot(pc, a_v)), (to_v, plant.MapQDotToVelocity(pc, a_q))):
        assert np.abs(got - ref).max() <= 1e-14 * max(np.abs(ref).max(), 1.0)


@pytest.mark.parametrize("seed", range(40))
def test_rank_revealing_qr_is_the_pseudo_inverse_and_the_null_space(seed):
    """The tension solve's decomposition against numpy's SVD on random matrices of every shape and rank:
    the same rank, t_p = pinv(A) Q to 1e-12 of its size (round-off of two factorisations), and N an
    orthonormal basis of the SVD's null space (N^T N = I, A N = 0, the two projectors equal), 1e-12."""
    rng = np.random.default_rng(seed)
    m, n = int(rng.integers(3, 26)), int(rng.integers(2, 26))
    r = int(rng.integers(1, min(m, n) + 1))
    A = rng.normal(size=(m, r)) @ rng.normal(size=(r, n)) * 10.0 ** rng.uniform(-3, 3)
    Q = rng.normal(size=m) * 10.0
    t_p, N = allocation.decompose(A, Q)
    U, sv, Vt = np.linalg.svd(A)
    rank = int(np.sum(sv > allocation.RANK_RTOL * sv[0]))
    assert rank == r and N.shape == (n, n - r)
    t_ref = Vt[:r].T @ ((U[:, :r].T @ Q) / sv[:r])
    assert np.abs(t_p - t_ref).max() <= 1e-12 * max(np.abs(t_ref).max(), 1.0)
    np.testing.assert_allclose(N.T @ N, np.eye(n - r), atol=1e-12)
    np.testing.assert_allclose(N @ N.T, Vt[r:].T @ Vt[r:], atol=1e-12)


@pytest.mark.parametrize("seed", range(30))
def test_compiled_nnls_is_scipys_and_meets_its_optimality_conditions(seed):
    """Lawson-Hanson compiled against scipy.optimize.nnls (another implementation of the same active set)
    on random problems of the shapes the tension QP makes ((s + 1) x 2 n_cables): the residuals E w - f
    agree to 1e-12 (w need not be unique, E w is), and w meets the KKT conditions of min ||E w - f||,
    w >= 0 (brute-force check of the active set: w >= 0, gradient g = E^T (f - E w) <= 0 where w = 0 and
    = 0 where w > 0, to 1e-12)."""
    rng = np.random.default_rng(seed)
    p, q = int(rng.integers(2, 8)), int(rng.integers(2, 48))
    E, f = rng.normal(size=(p, q)), rng.normal(size=p)
    w = np.empty(q)
    assert nnls(E, f, w, 50 * q) >= 0
    w_ref, _ = scipy_nnls(E, f)
    assert np.abs(E @ w - E @ w_ref).max() <= 1e-12
    g = E.T @ (f - E @ w)
    assert w.min() >= 0 and np.all(g[w == 0] <= 1e-12) and np.abs(g[w > 0]).max(initial=0.0) <= 1e-12


def _old_law(ctc, x, q_d, v_d, a_d):
    """The CTC law as it was written before it was compiled (the oracle): Drake's coordinate maps and
    inverse dynamics, the cable law in numpy, numpy's SVD and scipy's NNLS for the tension-bounded QP
    (Lawson-Hanson's least-distance reduction), cable_law's rest-length inversion; strokes zero,
    inverted at the reference, gains Kp only (the presets')."""
    plant, nq = ctc.plant, ctc.nq
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, x)
    qd_p, ad_p = np.zeros(nq), np.zeros(ctc.nv)
    qd_p[ctc.q_index], ad_p[ctc.v_index] = q_d, a_d
    vdot = ad_p + ctc.gains.kp * plant.MapQDotToVelocity(ctx, qd_p - x[:nq])
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(ctx, forces)
    tau = plant.CalcInverseDynamics(ctx, vdot, forces)
    xr = np.zeros_like(x)
    xr[ctc.q_index], xr[nq + ctc.v_index] = q_d, v_d
    J = ctc.jac.__class__(plant, ctc.jac.att, ctc.params, ctc.rest0, ctc.bilateral)
    Jv = np.array(J.at(x)[2])
    L, L_dot, _ = (np.array(a) for a in J.at(xr))
    k_s, b_s, l_a00, c_a = ctc.params
    z, u, d = np.zeros(ctc.n), ctc.u, ctc.d
    t_u = cable_law.tension(L[u], L_dot[u], ctc.rest0[u], z[u], z[u], k_s[u], b_s[u], l_a00[u], c_a[u],
                            bilateral=ctc.bilateral)
    A, Q = Jv[d].T, -tau - Jv[u].T @ t_u
    U, sv, Vt = np.linalg.svd(A)
    r = int(np.sum(sv > allocation.RANK_RTOL * sv[0]))
    t = Vt[:r].T @ ((U[:, :r].T @ Q) / sv[:r])
    N = Vt[r:].T
    if not ctc.bilateral and N.shape[1] and t.min() < ctc.t_min:
        scale = max(abs(t.max()), abs(t.min()), ctc.t_min, 1.0)
        tp = t / scale
        base = tp - N @ (N.T @ tp)
        E = np.vstack([N.T, (ctc.t_min / scale - base)[None, :]])
        e = np.zeros(N.shape[1] + 1)
        e[-1] = 1.0
        w, _ = scipy_nnls(E, e)
        res = E @ w - e
        t = (base + N @ (-res[:-1] / res[-1])) * scale
    rl = ctc.rest0.copy()
    rl[d] = cable_law.rest_length_for_moving_tension(t, L[d], L_dot[d], k_s[d], b_s[d], l_a00[d], c_a[d], z[d], z[d])
    return rl


@pytest.mark.parametrize("preset", ["thesis-ctc", "physical"])
def test_compiled_ctc_law_gives_the_old_solvers_rest_lengths(preset):
    """The compiled law (coordinate maps, kinematics, rank-revealing QR, Lawson-Hanson QP, inversion) against
    the law as written with Drake's maps, numpy's SVD and scipy's NNLS (:func:`_old_law`), on states
    recorded along 0.3 s of each preset's closed loop (the CTC's own samples, off the reference by the
    tracking error): the thesis preset (bilateral, 18 x 12 least squares) and the physical one
    (tension-only, 23 cables, the QP over 5 self-stress states, active at these samples). Rest lengths
    agree to 1e-12 m (round-off of two exact solves)."""
    s = replace(scenario.with_disturbance(scenario.load_scenario(preset), "none"), duration=0.3)
    st = station.build_station(s)
    ctc = st.ctc
    sim = Simulator(st.diagram)
    root = sim.get_mutable_context()
    for i in range(st.diagram.num_input_ports()):
        port = st.diagram.get_input_port(i)
        if not port.HasValue(root):
            port.FixValue(root, np.zeros(port.size()))
    ctx = ctc.GetMyContextFromRoot(root)
    worst, bounded = 0.0, 0
    for t in np.arange(0.05, 0.3, 0.025):
        sim.AdvanceTo(t)
        x = np.array(ctc._state.Eval(ctx))
        q_d, v_d, a_d = ctc.reference(root.get_time())
        rl, _, status = ctc.law(x, q_d, v_d, a_d, np.zeros(ctc.n), np.zeros(ctc.n), np.zeros(ctc.nv))
        bounded += status.method == "qp" and status.tensions.min() <= ctc.t_min + 1e-6
        worst = max(worst, np.abs(rl - _old_law(ctc, x, q_d, v_d, a_d)).max())
    assert worst <= 1e-12
    assert bounded > 0 if preset == "physical" else True
