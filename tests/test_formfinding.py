"""Force density method: prism self-stress and twist, Schek's fixed-node solve, the tower form.

Derivation used as the independent truth (regular p-prism, strut density -1, ring densities q_r,
vertical density q_v, Fourier mode k of the ring index, w = exp(2 pi i k / p)): the force-density
matrix splits into 2x2 blocks [[c_k + q_v - 1, -(q_v - w)], [-(q_v - conj w), c_k + q_v - 1]],
c_k = q_r (2 - 2 cos(2 pi k / p)). Mode 0 (heights) is singular iff q_v = 1; mode 1 (the plan shape)
then iff c_1^2 = |1 - w|^2, i.e. q_r = 1 / (2 sin(pi / p)) (= 1/sqrt(3) for p = 3), with null vector
top / bottom = c_1 / (1 - w): equal radii (this is the "equal top/bottom radii" convention) and a
phase pi/2 - pi/p along the verticals, so a strut (bottom i -> top i+1) spans pi/2 + pi/p
(150 deg for p = 3, as in the S3 reference file).
"""

import math

import numpy as np
import pytest

from tensdrake import catalog, formfinding as ff
from tensdrake.model import ModelError

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


@pytest.mark.parametrize("p", [3, 4, 5, 6, 8])
def test_prism_force_densities_and_twist_from_the_null_space(p):
    eq = ff.prism_equilibrium(p)
    # densities and angles are root-found to ~1e-15: 1e-12 leaves round-off room only
    assert eq.force_densities["strut"] == -1.0
    assert eq.force_densities["vertical"] == pytest.approx(1.0, abs=1e-12)
    assert eq.force_densities["top"] == pytest.approx(1 / (2 * math.sin(math.pi / p)), abs=1e-12)
    assert eq.force_densities["bottom"] == eq.force_densities["top"]
    assert eq.radius_ratio == pytest.approx(1.0, abs=1e-12)
    assert eq.twist == pytest.approx(math.pi / 2 - math.pi / p, abs=1e-12)
    assert eq.strut_twist == pytest.approx(math.pi / 2 + math.pi / p, abs=1e-12)


def test_three_prism_literature_values():
    eq = ff.prism_equilibrium(3)
    assert eq.force_densities["top"] == pytest.approx(1 / math.sqrt(3), abs=1e-12)
    assert math.degrees(eq.strut_twist) == pytest.approx(150.0, abs=1e-10)   # 90 + 180/3


def test_s3_reference_geometry_has_the_computed_twist():
    """The S3 reference (read off the author's files) spans 150 deg along each strut."""
    ref = catalog.reference("s3_simplex")["geometry_derived"]["nodes_thesis_base_frame_X_along_11_to_21"]
    for k in (1, 2, 3):
        b, t = np.array(ref[f"{k}1"]), np.array(ref[f"{k}2"])
        cosang = (b[:2] @ t[:2]) / (np.linalg.norm(b[:2]) * np.linalg.norm(t[:2]))
        assert math.acos(cosang) == pytest.approx(ff.prism_equilibrium(3).strut_twist, abs=1e-9)


@pytest.mark.parametrize("p", [3, 5])
def test_rank_formulation_finds_the_same_twist(p):
    # a V-shaped minimum located by bounded golden section: ~1e-8 rad is what it can resolve
    assert ff.prism_self_stress_twist(p) == pytest.approx(ff.prism_equilibrium(p).twist, abs=1e-6)


def test_prism_self_stress_only_at_the_equilibrium_twist():
    eq = ff.prism_equilibrium(3)
    elems, groups = ff.prism_connectivity(3)
    x = ff.prism_positions(3, eq.twist)
    A = ff.nodal_equilibrium_matrix(x, elems)
    q = np.array([eq.force_densities[g] for g in groups])
    t = ff.member_forces(x, elems, q)
    assert np.max(np.abs(A @ t)) < 1e-12           # the force densities are a self-stress
    assert np.linalg.matrix_rank(A, tol=1e-9) == 11  # 12 elements: exactly one self-stress
    for off in (-0.2, 0.1, 0.4):
        A2 = ff.nodal_equilibrium_matrix(ff.prism_positions(3, eq.twist + off), elems)
        assert np.linalg.matrix_rank(A2, tol=1e-9) == 12


def test_schek_fixed_nodes_star_net():
    """One free node tied to four supports: x = (sum q_i x_i + P) / sum q_i."""
    supports = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 2.0, 0], [0, -1.0, 0.5]])
    q = np.array([1.0, 2.0, 0.5, 3.0])
    P = np.array([0.1, -0.2, -1.0])
    x = np.vstack([supports, np.zeros(3)])
    elems = [(4, i) for i in range(4)]
    loads = np.zeros((5, 3))
    loads[4] = P
    sol = ff.solve_fixed_nodes(elems, q, x, fixed=[0, 1, 2, 3], loads=loads)
    np.testing.assert_allclose(sol[4], (q @ supports + P) / q.sum(), atol=1e-14)
    np.testing.assert_array_equal(sol[:4], supports)


def test_schek_rejects_self_stressed_densities():
    eq = ff.prism_equilibrium(3)
    elems, groups = ff.prism_connectivity(3)
    with pytest.raises(ModelError, match="singular"):
        ff.solve_fixed_nodes(elems, [eq.force_densities[g] for g in groups], ff.prism_positions(3, 0.3),
                             fixed=[0, 1, 2])


def _node_imbalance(form):
    """Independent nodal balance: sum over elements of force x unit vector at each free node."""
    x = form.positions
    f = np.zeros_like(x)
    for (i, j), q in zip(form.elements, form.force_densities):
        f[i] += q * (x[j] - x[i])      # tension q L pulls i towards j
        f[j] += q * (x[i] - x[j])
    return np.max(np.abs(f[form.p:]))


@pytest.mark.parametrize("stages,p", [(1, 3), (2, 3), (4, 3), (10, 3), (3, 5)])
def test_tower_form_is_a_self_stress(stages, p):
    form = ff.prism_tower_form(stages, p, radius=0.25, stage_height=0.5, overlap=0.15)
    # forces ~ 0.1..1 N per unit density: 1e-9 N is round-off from the angle root finding
    assert _node_imbalance(form) < 1e-9
    q = form.force_densities
    assert np.all(q[form.is_strut] < 0) and np.all(q[~form.is_strut] > 0)
    r = np.linalg.norm(form.positions[:, :2], axis=1)
    np.testing.assert_allclose(r, 0.25, atol=1e-12)
    z = form.positions[:, 2].reshape(2 * stages, p)
    assert np.all(np.ptp(z, axis=1) == 0) and np.all(np.diff(z[::2, 0]) > 0)  # rings level, stages rise


def test_one_stage_tower_is_the_prism():
    form = ff.prism_tower_form(1, 3)
    eq = ff.prism_equilibrium(3)
    x = form.positions
    assert math.atan2(x[3, 1], x[3, 0]) - math.atan2(x[0, 1], x[0, 0]) == pytest.approx(eq.twist, abs=1e-10)


def test_bad_input():
    with pytest.raises(ModelError, match="p >= 3"):
        ff.prism_equilibrium(2)
    with pytest.raises(ModelError, match="stages >= 1"):
        ff.prism_tower_form(0)
    with pytest.raises(ModelError, match="overlap"):
        ff.prism_tower_form(2, overlap=2.0)
    with pytest.raises(ModelError, match="force densities given"):
        ff.force_density_matrix([(0, 1)], [1.0, 2.0], 2)
    with pytest.raises(ModelError, match="outside"):
        ff.incidence_matrix([(0, 5)], 3)


def test_tower_residual_method_agrees_with_the_independent_balance():
    form = ff.prism_tower_form(3, 3, radius=0.25, stage_height=0.5, overlap=0.15)
    assert form.residual() < 1e-9
    perturbed = ff.TowerForm(form.stages, form.p, form.positions, form.elements, form.groups, form.stage_of,
                             form.force_densities * np.where(form.is_strut, 1.1, 1.0))
    assert perturbed.residual() == pytest.approx(_node_imbalance(perturbed), rel=1e-12)
    assert perturbed.residual() > 1e-3


def test_nodal_equilibrium_matrix_takes_masks_or_indices_and_2d():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    elems = [(0, 1), (1, 2), (2, 0)]
    A = ff.nodal_equilibrium_matrix(x, elems)
    assert A.shape == (6, 3)
    np.testing.assert_allclose(A[:, 0], [-1, 0, 1, 0, 0, 0])   # gradient of element 0's length
    np.testing.assert_array_equal(ff.nodal_equilibrium_matrix(x, elems, free=[1, 2]),
                                  ff.nodal_equilibrium_matrix(x, elems, free=np.array([False, True, True])))
    with pytest.raises(ModelError, match="outside"):
        ff.nodal_equilibrium_matrix(x, elems, free=[3])
    with pytest.raises(ModelError, match="loads"):
        ff.solve_fixed_nodes(elems, [1.0, 1.0, 1.0], np.c_[x, np.zeros(3)], fixed=[0, 1], loads=np.zeros((3, 2)))
