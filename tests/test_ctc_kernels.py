"""The computed-torque controller's cheap per-sample paths against independent truths: the compiled
cable Jacobian vs Drake's point Jacobians on every catalog structure, and the exact tension QP vs a
Clarabel program."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.tree import BodyIndex, JacobianWrtVariable

from tensdrake.systems.cables import joint_tree
from tensdrake.systems.controllers.computed_torque import CableJacobian
from tensdrake import allocation, cable_law
from tensdrake.tree_kernels import CableWorkspace, _cable_jacobian_py, cable_kernel

from test_cable_paths import STRUCTURES, setup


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
    from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions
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
    from tensdrake import catalog
    from tensdrake.tree_kernels import _rest_lengths_for_moving_tension_py, rest_lengths_for_moving_tension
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
