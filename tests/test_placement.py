"""Placement solvers and criteria against independent truths: enumeration (the oracle), the product
form of eq. 6.4, the Lyapunov Gramians (eqs. 7.23-7.24, 7.28-7.29, appendix A), rotation invariance.

Tolerances: optimal values agree to 1e-9 relative (enumeration and MILP evaluate the same objective
on the same placement; the MILP's own tolerance, 1e-6, only decides when to stop looking); Gramian
diagonals to 1e-9 relative (both are closed forms of the same integral, round-off only).
"""

import math

import numpy as np
import pytest
import scipy.linalg

from tensdrake import catalog, fem
from tensdrake.model import ModelError
from tensdrake.placement import gramian, hankel, sensitivity
from tensdrake.placement.ga import GASettings, solve_ga
from tensdrake.placement.heuristic import enumerate_best, local_search
from tensdrake.placement.milp import solve_exact
from tensdrake.placement.objectives import GeoMean, MaxMin, MinEig, Quadratic
from tensdrake.placement.responses import thesis_table


def _psd(rng, N, k):
    G = rng.normal(size=(N, k, k))
    return np.einsum("jab,jcb->jac", G, G)


def _assert_same_optimum(p, obj, n):
    best, ties, _ = enumerate_best(obj, n)
    assert p.proven
    assert p.objective == pytest.approx(best, rel=1e-9, abs=1e-12)
    assert p.cables in ties


@pytest.mark.parametrize("seed", [0, 1])
def test_quadratic_milp_equals_enumeration_on_random_instances(seed):
    rng = np.random.default_rng(seed)
    N = 13
    X = rng.normal(size=(N, 6))
    Q = sum(np.abs(np.outer(x, x)) - np.outer(x, x) for x in X.T)
    Q += 0.3 * rng.normal(size=(N, N))          # signs of every kind, not only the ch. 6 structure
    obj = Quadratic(Q)
    for n in (2, 5, 9):
        _assert_same_optimum(solve_exact(obj, n, engine="bnb"), obj, n)


@pytest.mark.parametrize("seed", [0, 1])
def test_maxmin_milp_with_concave_pieces_equals_enumeration(seed):
    """Linear rows plus a 2x2 minimum-eigenvalue piece and a geometric-mean piece (outer approximation)."""
    rng = np.random.default_rng(seed)
    N = 12
    linear = np.vstack([rng.random((4, N)) ** 3, np.zeros((2, N))])
    pieces = [MinEig(_psd(rng, N, 2)), GeoMean(_psd(rng, N, 2), _psd(rng, N, 2))]
    weights = np.array([[0, 0]] * 4 + [[1, 0], [0, 1]], float)
    obj = MaxMin(linear, pieces, weights)
    for n in (2, 6):
        _assert_same_optimum(solve_exact(obj, n, engine="bnb"), obj, n)
    _assert_same_optimum(solve_exact(obj, 4, engine="highs"), obj, 4)


def test_cuts_are_global_overestimators_exact_where_taken():
    rng = np.random.default_rng(3)
    N = 10
    for piece in (MinEig(_psd(rng, N, 3)), GeoMean(_psd(rng, N, 2), _psd(rng, N, 2))):
        C = (rng.random((200, N)) < 0.5).astype(float)
        v = piece.values(C)
        for c in C[:20]:
            w = piece.cut(c)
            assert w @ c == pytest.approx(piece.values(c[None])[0], rel=1e-9, abs=1e-12)
            assert np.all(C @ w >= v - 1e-9 * np.abs(v).max())


def test_balanced_sensitivity_quadratic_form_is_the_rectified_product():
    """c^T Q c (6.5) equals 4 sum w_i S_i with S_i from the rectified sums (6.3)-(6.4), every placement."""
    tab = thesis_table()
    Q = sensitivity.sensitivity_matrix(tab)
    C = ((np.arange(1, 2 ** 12)[:, None] >> np.arange(12)) & 1).astype(float)
    assert np.allclose(np.einsum("pi,ij,pj->p", C, Q, C), sensitivity.balanced_sensitivity(tab, C), rtol=1e-12)
    assert np.all(np.diag(Q) == 0) and np.all(Q >= 0)    # one cable never moves a DOF both ways


def test_thesis_table_optimum_is_the_diagonal_cables_and_milp_is_exact_for_every_n():
    """Ch. 6 / Fig. 38: three actuators go to the diagonal cables (C2, C7, C10)."""
    obj = sensitivity.sensitivity_objective(thesis_table())
    for n in range(1, 13):
        p = solve_exact(obj, n, engine="bnb")
        _assert_same_optimum(p, obj, n)
        if n == 3:
            assert p.cables == [2, 7, 10]


def test_ga_table_13_is_seeded_and_finds_the_s3_optimum():
    obj = sensitivity.sensitivity_objective(thesis_table())
    a, b = solve_ga(obj, 6, GASettings(), seed=4), solve_ga(obj, 6, GASettings(), seed=4)
    assert a.cables == b.cables and a.objective == b.objective
    assert not a.proven
    assert a.objective == pytest.approx(enumerate_best(obj, 6)[0], rel=1e-12)


def test_local_search_never_beats_the_optimum_and_bad_sizes_are_refused():
    obj = sensitivity.sensitivity_objective(thesis_table())
    for n in (3, 7):
        assert obj(local_search(obj, n))[0] <= enumerate_best(obj, n)[0] + 1e-12
    with pytest.raises(ModelError, match="integer in 1..12"):
        solve_exact(obj, 13)
    with pytest.raises(ModelError, match="too many"):
        enumerate_best(Quadratic(np.eye(40)), 20)


# --------------------------------------------------------------------------------------------------
# Gramian criteria on the FEM
# --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tower_op():
    return gramian.modal_data(fem.assemble(catalog.load("tower")))


def test_modal_energies_are_the_lyapunov_gramian_diagonals_of_appendix_a():
    """Eqs. (7.24)/(7.29): sum_j b_ij^2 / (4 zeta Omega) and sum_j c_ji^2 / (4 zeta Omega) are the diagonals of
    the steady-state Gramians of the modal state space (7.19-7.21), on appendix A's planar structure."""
    model = catalog.planar(cable_contraction=0.05)
    F = fem.assemble(model, mass_model="thesis", stiffness_model="thesis")
    op = gramian.modal_data(F, candidates=F.names, zeta=0.02)
    sysm = fem.modal_state_space(F, F.names, F.names, zeta=0.02)
    A, B, C = (np.asarray(x) for x in (sysm.A, sysm.B, sysm.C))
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    m = op.n_modes
    four_zw = 4 * 0.02 * op.omega
    E = gramian.mode_energies([op], "degc", basis_free=False).values(np.ones(3))[0, 0]
    Eo = gramian.mode_energies([op], "dego", basis_free=False).values(np.ones(3))[0, 0]
    assert np.allclose(np.diag(Wc)[m:], E / four_zw, rtol=1e-9)
    assert np.allclose(np.diag(Wo)[m:], Eo / four_zw, rtol=1e-9)
    Wc_j, Wo_j = hankel.cable_gramians(op)                 # the per-cable Gramians sum to the full ones
    assert np.allclose(Wc_j.sum(axis=0), Wc, rtol=1e-9, atol=1e-15)
    assert np.allclose(Wo_j.sum(axis=0), Wo, rtol=1e-9, atol=1e-12 * np.abs(Wo).max())


@pytest.mark.parametrize("kind", ["degc", "dego", "debi"])
@pytest.mark.parametrize("basis_free", [False, True])
def test_criteria_lie_in_0_1_and_reach_1_with_every_cable(tower_op, kind, basis_free):
    E = gramian.mode_energies([tower_op], kind, basis_free=basis_free)
    N = len(tower_op.candidates)
    rng = np.random.default_rng(0)
    for n in (2, 7, N):
        crit = gramian.build_criterion(E, n, kind)
        C = np.zeros((50, N))
        for r in range(50):
            C[r, rng.choice(N, n, replace=False)] = 1.0
        vals = np.array([crit.value(c) for c in C])
        assert np.all((vals >= 0) & (vals <= 1 + 1e-12))
    assert crit.value(np.ones(N)) == pytest.approx(1.0, rel=1e-12)


def test_basis_free_criterion_ignores_rotations_inside_repeated_modes(tower_op):
    """The tower's 3-fold symmetry gives pairs of equal frequencies; a random rotation inside every pair
    changes the thesis's per-mode criterion (and its optimum) but not the basis-free one."""
    pairs = [c for c in gramian.clusters(tower_op.omega) if c.size == 2]
    assert len(pairs) == 6
    N = len(tower_op.candidates)
    rotated = tower_op.rotated(np.random.default_rng(7))
    n = 4
    C = np.zeros((math.comb(N, n), N))
    for r, idx in enumerate(__import__("itertools").combinations(range(N), n)):
        C[r, list(idx)] = 1.0
    for kind in ("degc", "dego", "debi"):
        a = gramian.build_criterion(gramian.mode_energies([tower_op], kind), n, kind)
        b = gramian.build_criterion(gramian.mode_energies([rotated], kind), n, kind)
        assert np.allclose(a.objective(C), b.objective(C), rtol=1e-9, atol=1e-12)
    a = gramian.build_criterion(gramian.mode_energies([tower_op], "degc", basis_free=False), n, "degc")
    b = gramian.build_criterion(gramian.mode_energies([rotated], "degc", basis_free=False), n, "degc")
    assert np.max(np.abs(a.objective(C) - b.objective(C))) > 1e-2
    assert int(np.argmax(a.objective(C))) != int(np.argmax(b.objective(C)))


def test_one_cable_cannot_reach_a_repeated_pair(tower_op):
    """A rank-one input leaves one direction of a 2-D eigenspace uncontrolled: n = 1 scores 0 basis-free."""
    crit = gramian.build_criterion(gramian.mode_energies([tower_op], "degc"), 1, "degc")
    assert not crit.reachable.all()
    assert crit.value(np.eye(len(tower_op.candidates))[0]) == 0.0


@pytest.mark.parametrize("kind,basis_free,n", [("degc", False, 3), ("dego", True, 5), ("debi", True, 2),
                                               ("debi", False, 6)])
def test_exact_milp_equals_enumeration_on_the_tower(tower_op, kind, basis_free, n):
    crit = gramian.build_criterion(gramian.mode_energies([tower_op], kind, basis_free=basis_free), n, kind)
    _assert_same_optimum(solve_exact(crit.objective, n, engine="bnb"), crit.objective, n)


def test_normalisers_are_exact(tower_op):
    """N_i(n) from sorting / enumeration equals the maximum over every placement, mode by mode."""
    E = gramian.mode_energies([tower_op], "degc")
    n = 3
    crit = gramian.build_criterion(E, n, "degc")
    N = len(tower_op.candidates)
    C = np.zeros((math.comb(N, n), N))
    for r, idx in enumerate(__import__("itertools").combinations(range(N), n)):
        C[r, list(idx)] = 1.0
    assert np.allclose(E.values(C)[:, 0].max(axis=0), crit.normalisers, rtol=1e-12)


def test_hankel_singular_values_match_python_control(tower_op):
    """(7.32)-(7.33): sqrt(eig(W_c W_o)) from the per-cable Gramians (linear in the placement) equals
    python-control's balanced-truncation HSVs (slycot) of the collocated system. 1e-6 relative: slycot
    solves the Lyapunov equations by another (Hammarling) method, and the smallest HSVs lose digits."""
    control = pytest.importorskip("control")
    A, B, C = hankel.modal_matrices(tower_op)
    grams = hankel.cable_gramians(tower_op)
    c = np.zeros(len(tower_op.candidates))
    c[[0, 4, 9, 13]] = 1.0
    on = c > 0
    ours = hankel.hankel_values(grams, c[None])[0]
    ref = np.sort(control.hsvd(control.ss(A, B[:, on], C[on], np.zeros((on.sum(), on.sum())))))[::-1]
    big = ref > 1e-6 * ref[0]
    assert np.allclose(ours[big], ref[big], rtol=1e-6)


def test_time_limit_returns_the_incumbent_with_a_valid_bound():
    """tower-6 (96 cables, 99 modes), n = 6: not provable in a second; the answer says so, with an upper
    bound that enumeration-free truth cannot contradict (bound >= objective >= the local search's)."""
    op = gramian.modal_data(fem.assemble(catalog.load("tower-6")))
    crit = gramian.build_criterion(gramian.mode_energies([op], "degc", basis_free=False), 6, "degc")
    p = solve_exact(crit.objective, 6, engine="highs", time_limit=1.0)
    assert not p.proven and p.bound >= p.objective >= crit.objective(local_search(crit.objective, 6))[0] - 1e-12
    assert p.info["stopped"] == "time limit"
