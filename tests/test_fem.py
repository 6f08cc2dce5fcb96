"""The nodal FEM (thesis ch. 7.1-7.3) on the tower, the S3 simplex and analytic cases."""

import dataclasses
import math

import numpy as np
import pytest

from tensdrake import catalog, fem
from tensdrake.model import Cable, Joint, ModelError, Node, Strut, Tensegrity


@pytest.fixture(scope="module")
def tower():
    return catalog.load("tower")


@pytest.fixture(scope="module")
def s3():
    return catalog.load("s3-simplex")


# --------------------------------------------------------------------------------------------------
# The tower
# --------------------------------------------------------------------------------------------------

def test_tower_has_18_dof_and_18_positive_modes(tower):
    F = fem.assemble(tower)
    assert F.n_dof == 18 and F.dof_names[0] == "4.x" and F.dof_names[-1] == "9.z"   # nodes 1-3 fixed
    m = fem.modes(F)
    assert m.omega.size == 18 and m.excluded == 0 and m.negative == 0
    np.testing.assert_allclose(m.Phi.T @ F.M @ m.Phi, np.eye(18), atol=1e-10)        # mass-normalised
    np.testing.assert_allclose(m.Phi.T @ F.K @ m.Phi, np.diag(m.omega ** 2), rtol=0, atol=1e-7 * m.omega[-1] ** 2)
    assert np.all(np.diff(m.omega) >= 0)
    # Three-fold symmetry: the modes come as pairs and singles; the first two are a pair.
    assert m.omega[1] / m.omega[0] - 1 < 1e-8
    # 12 cable-dominated modes below 100 Hz, 6 strut-axial modes in the kHz range (EA / l >> k_s / l0).
    f = m.frequencies_Hz
    assert f[11] < 100 and f[12] > 1000


def test_tower_fem_modes_dict(tower):
    out = fem.fem_modes(tower)
    assert set(out) >= {"frequencies_Hz", "damping_ratios", "excluded_modes", "dof"}
    assert out["dof"] == 18 and out["excluded_modes"] == 0 and len(out["frequencies_Hz"]) == 18
    assert out["frequencies_Hz"] == sorted(out["frequencies_Hz"])
    assert all(z > 0 for z in out["damping_ratios"])
    thesis = fem.fem_modes(tower, mass_model="thesis")
    # Same K, different M: the thesis mass (7.8) is much heavier at a fixed-end node, frequencies drop.
    assert thesis["frequencies_Hz"][0] < out["frequencies_Hz"][0]


def test_literal_assembly_equals_scatter(tower, s3):
    for model in (tower, s3):
        for mass_model in fem.MASS_MODELS:
            F = fem.assemble(model, mass_model=mass_model, strut_prestress="balance" if model is s3 else None)
            np.testing.assert_allclose(fem.assemble_literal(F, "K"), F.K, rtol=0, atol=1e-9 * np.abs(F.K).max())
            np.testing.assert_allclose(fem.assemble_literal(F, "M"), F.M, rtol=0, atol=1e-12 * np.abs(F.M).max())


def test_incidence_operator_properties_7_7(tower):
    F = fem.assemble(tower)
    Pi = fem.incidence_operator(F, reduced=False)
    assert set(np.unique(Pi)) == {0.0, 1.0}
    np.testing.assert_array_equal(Pi.sum(axis=0), np.ones(Pi.shape[1]))           # each local DOF: one node
    n_ej = np.bincount(F.nodes.ravel(), minlength=len(tower.nodes))               # elements at node j
    np.testing.assert_array_equal(Pi.sum(axis=1), np.repeat(n_ej, 3))
    # Reduced (free DOF only): columns of local DOF at the fixed nodes 1-3 are empty.
    Pr = fem.incidence_operator(F)
    at_free = np.repeat(F.nodes.ravel() >= 3, 3)
    np.testing.assert_array_equal(Pr.sum(axis=0), at_free.astype(float))
    np.testing.assert_array_equal(Pr.sum(axis=1), np.repeat(n_ej[3:], 3))
    Psi = fem.element_selector(4, F.n_elements, 3)
    assert Psi.shape == (6 * F.n_elements, 6) and np.array_equal(Psi.T @ Psi, np.eye(6))


def test_collocated_jacobians_are_transposes_and_state_space_shapes(tower):
    F = fem.assemble(tower)
    p = ["C1", "C7", "C12"]
    Ja, Js = fem.force_jacobians(F, p, p)
    assert Ja.shape == (18, 3) and Js.shape == (3, 18)
    np.testing.assert_array_equal(Ja, Js.T)
    # Column of J_a = the element's projection vector h scattered to its free node DOF.
    e = F.element_index("C7")
    col = np.zeros(3 * len(tower.nodes))
    a, b = F.nodes[e]
    col[3 * a:3 * a + 3] -= F.direction[e]
    col[3 * b:3 * b + 3] += F.direction[e]
    np.testing.assert_allclose(Ja[:, 1], F.basis.T @ col, atol=1e-15)
    # Non-collocated placement vectors (0/1 over all 21 elements).
    a_vec = np.zeros(F.n_elements)
    a_vec[[6, 7]] = 1
    s_vec = np.zeros(F.n_elements)
    s_vec[[8, 9, 10, 11, 12]] = 1
    sys = fem.modal_state_space(F, a_vec, s_vec, zeta=0.02)
    assert sys.A.shape == (36, 36) and sys.B.shape == (36, 2) and sys.C.shape == (5, 36)
    assert np.all(sys.B[:18] == 0) and np.all(sys.C[:, 18:] == 0) and np.all(sys.D == 0)
    assert sys.input_labels == [F.names[6], F.names[7]]
    assert sys.output_labels == [F.names[i] for i in (8, 9, 10, 11, 12)]
    # Modal damping 2 zeta Omega on the diagonal, and stable.
    m = fem.modes(F)
    np.testing.assert_allclose(-np.diag(sys.A)[18:], 2 * 0.02 * m.omega, rtol=1e-12)
    assert np.all(np.linalg.eigvals(sys.A).real < 0)


def test_state_space_dc_gain_is_the_static_force_response(tower):
    """Second formulation: y = G J_s K^-1 J_a u at s = 0 (static FEM solve), against the modal model."""
    F = fem.assemble(tower)
    p = ["C3", "C9", "C14"]
    sys = fem.modal_state_space(F, p, p, zeta=0.05)
    Ja, Js = fem.force_jacobians(F, p, p)
    static = np.diag(F.gain[[F.element_index(n) for n in p]]) @ Js @ np.linalg.solve(F.K, Ja)
    dc = -sys.C @ np.linalg.solve(sys.A, sys.B)
    np.testing.assert_allclose(dc, static, rtol=1e-8, atol=1e-10 * np.abs(static).max())


# --------------------------------------------------------------------------------------------------
# The geometric stiffness against finite differences of the internal forces
# --------------------------------------------------------------------------------------------------

def _fd_stiffness(F, step, elements=None):
    """-d f_internal / dq by the 4th-order central difference (truncation ~ step^4 f^(5))."""
    d, n = F.dim, len(F.model.nodes)
    x0 = F.positions
    cols = []
    for k in range(F.n_dof):
        dx = (F.basis[:, k] * step).reshape(n, d)
        pad = np.zeros((n, 3))
        pad[:, :d] = dx
        f = {c: fem.nodal_internal_forces(F, x0 + c * pad, elements) for c in (-2, -1, 1, 2)}
        df = (8 * (f[1] - f[-1]) - (f[2] - f[-2])) / (12 * step)
        cols.append(-(F.basis.T @ df))
    return np.array(cols).T


@pytest.mark.parametrize("name,prestress", [("tower", None), ("tower", "balance"), ("s3-simplex", "balance"),
                                            ("planar", None)])
def test_tangent_stiffness_is_minus_the_internal_force_derivative(name, prestress):
    """Independent truth: K = -d f_internal / dx by finite differences (step 1e-5 m, 4th order:
    truncation and round-off ~1e-10 of max |K|, which the stiff struts set; tolerance 1e-8).
    The cables alone: their K part, and its geometric part (K_cables minus their material part
    J_a G J_s) against the difference of the cables' forces minus that material part, to 1e-6 of the
    geometric term (the strain: 2.6e-4 to 11 % of the cable stiffness)."""
    F = fem.assemble(catalog.load(name), strut_prestress=prestress)
    K_fd = _fd_stiffness(F, 1e-5)
    np.testing.assert_allclose(K_fd, F.K, rtol=0, atol=1e-8 * np.abs(F.K).max())
    cables = F.cable_names
    Kc = fem.assemble_literal(F, "K", elements=cables)
    Kc_fd = _fd_stiffness(F, 1e-5, elements=cables)
    np.testing.assert_allclose(Kc_fd, Kc, rtol=0, atol=1e-8 * np.abs(Kc).max())
    Ja, Js = fem.force_jacobians(F, cables, cables)
    K_mat = Ja @ np.diag(F.gain[len(F.model.struts):]) @ Js
    K_geo = Kc - K_mat
    assert np.abs(K_geo).max() > 1e-4 * np.abs(Kc).max()     # S3: strain 2.6e-4; tower 11 %
    np.testing.assert_allclose(Kc_fd - K_mat, K_geo, rtol=0, atol=1e-6 * np.abs(K_geo).max())
    # The thesis form (7.9) has the same geometric term (it differs in the material term only).
    Fh = fem.assemble(catalog.load(name), strut_prestress=prestress, stiffness_model="thesis")
    Kh = fem.assemble_literal(Fh, "K", elements=cables)
    Ja_h, Js_h = fem.force_jacobians(Fh, cables, cables)
    np.testing.assert_allclose(Kh - Ja_h @ np.diag(Fh.gain[len(F.model.struts):]) @ Js_h, K_geo,
                               rtol=0, atol=1e-12 * np.abs(Kc).max())


def test_string_with_a_point_mass_analytic():
    """Two collinear cables from fixed anchors to a middle mass m: axial omega^2 = 2 k_s / (l0 m),
    transverse omega^2 = 2 T / (l m) (the geometric term alone), T = k_s (l - l0) / l0."""
    l, l0, ks, m = 0.5, 0.45, 800.0, 0.3
    # A node is free only on a body: P is the end of a strut P-Q along z on a ball joint at Q (its
    # lateral stiffness is a pendulum's, zero without gravity; its axial one is stiff), mass lumped at P.
    nodes = (Node("A", (-l, 0, 0)), Node("P", (0, 0, 0)), Node("B", (l, 0, 0)), Node("Q", (0, 0, 1.0)))
    struts = (Strut("S", ("P", "Q"), diameter=0.01, mass=1e-9, axial_stiffness=1e9),)
    cables = (Cable("C1", ("A", "P"), specific_stiffness=ks, rest_length=l0),
              Cable("C2", ("P", "B"), specific_stiffness=ks, rest_length=l0))
    joints = (Joint("J", "ball", child="S", node="Q"),)
    model = Tensegrity("string", nodes, struts, cables, joints=joints, gravity=(0, 0, 0))
    F = fem.assemble(model, node_masses={"P": m})
    md = fem.modes(F)
    T = ks * (l - l0) / l0
    # x: the two cables (axial); y: geometric only; z: the (very stiff) strut.
    expected = sorted([math.sqrt(2 * T / (l * m)), math.sqrt(2 * ks / (l0 * m))])
    np.testing.assert_allclose(md.omega[:2], expected, rtol=1e-7)   # strut mass 1e-9 kg perturbs 1e-9
    assert md.omega[2] > 100 * md.omega[1]


# --------------------------------------------------------------------------------------------------
# The S3 simplex
# --------------------------------------------------------------------------------------------------

def test_s3_dof_from_its_joints(s3):
    F = fem.assemble(s3)
    # Node 11 fixed (ball), 21 on the X line (1 DOF), 31 in the base plane (2), 12/22/32 free (9).
    assert F.n_dof == 12
    assert [n for n in F.dof_names if n.startswith(("21", "31"))] == ["21.t1", "31.t1", "31.t2"]
    np.testing.assert_allclose(F.basis[6:9, F.dof_names.index("21.t1")], [1, 0, 0])


def test_s3_balancing_strut_forces_are_the_tables_100_N(s3):
    """The author's rest-length table was made for 100 N strut compression: the strut forces that
    balance its cable tensions (least squares at the 12 free DOF) come out as that. Tolerance 1e-4:
    the three zero-force cables C4, C5, C11 sit 2.4e-8 (relative) above their lengths by the table's
    rounding, i.e. carry -0.0034 N each, which shifts the strut forces by ~3e-3 N."""
    F = fem.assemble(s3, strut_prestress="balance")
    np.testing.assert_allclose(F.force[:3], -100.0, rtol=1e-4)
    assert np.linalg.norm(fem.equilibrium_residual(F)) < 0.01    # those cables' rounding force, unbalanced
    assert np.linalg.norm(fem.equilibrium_residual(fem.assemble(s3))) > 10.0   # unprestressed struts: not
    for name in ("C4", "C5", "C11"):
        assert abs(F.force[F.element_index(name)]) < 0.01


def _rank(F):
    on = np.array([nm not in F.slack for nm in F.names], dtype=float)
    Ja, _ = fem.force_jacobians(F, on, on)
    return np.linalg.matrix_rank(Ja, tol=1e-9 * np.abs(Ja).max())


def test_s3_modes_12_minus_0(s3):
    """12 DOF, 15 elements, equilibrium matrix of rank 12: no mechanism (Maxwell-Calladine
    m = 12 - 12 = 0) and 3 states of self-stress. So all 12 modes are positive (12 - 0 excluded) even
    without prestress. The three zero-force cables C4, C5, C11 (0.612 m) are what closes the
    mechanism: with them slack (rest lengths 1 % long) the 12 other elements have rank 11, one
    infinitesimal mechanism: a zero mode without prestress (excluded, 11 kept), and with prestress a
    positive mode whose frequency grows as sqrt(prestress) (geometric stiffness ~ force)."""
    F = fem.assemble(s3, strut_prestress="balance")
    assert F.slack == [] and _rank(F) == 12
    m = fem.modes(F)
    assert m.omega.size == 12 and m.excluded == 0 and m.negative == 0
    m0 = fem.modes(fem.assemble(s3.with_rest_lengths(s3.cable_lengths())))
    assert m0.omega.size == 12 and m0.excluded == 0
    long_ = [1.01 if c.name in ("C4", "C5", "C11") else 1.0 for c in s3.cables]
    no_pre = s3.with_rest_lengths(s3.cable_lengths() * np.array(long_))
    Fn = fem.assemble(no_pre)
    assert Fn.slack == ["C4", "C5", "C11"] and _rank(Fn) == 11
    mn = fem.modes(Fn)
    assert mn.excluded == 1 and mn.omega.size == 11
    low = []
    for force in (10.0, 1000.0):
        m_ = catalog.s3_simplex(force)
        rl = [c.rest_length * (1.01 if c.name in ("C4", "C5", "C11") else 1.0) for c in m_.cables]
        Fp = fem.assemble(m_.with_rest_lengths(rl), strut_prestress="balance")
        mp = fem.modes(Fp)
        assert mp.omega.size == 12 and mp.excluded == 0
        low.append(mp.omega[0])
    # 100 x the force: 10 x the mechanism frequency (to 2 %: the material terms change slightly too).
    assert low[1] / low[0] == pytest.approx(10.0, rel=0.02)


# --------------------------------------------------------------------------------------------------
# Element matrices
# --------------------------------------------------------------------------------------------------

def test_consistent_mass_reproduces_rigid_bar_inertia():
    m, l = 0.7, 0.4
    M = fem.element_mass(m, 3, "consistent")
    v = np.array([0.3, -0.2, 0.5])
    assert np.concatenate([v, v]) @ M @ np.concatenate([v, v]) == pytest.approx(m * v @ v)   # translation
    w = np.array([0.0, 1.0, 0.0]) * 0.25 * l        # rotation rate 0.5 rad/s about z, ends at +-w
    ke = 0.5 * np.concatenate([-w, w]) @ M @ np.concatenate([-w, w])
    assert ke == pytest.approx(0.5 * (m * l ** 2 / 12) * 0.5 ** 2)
    Mt = fem.element_mass(m, 2, "thesis")
    np.testing.assert_array_equal(Mt, m * np.array([[2, 0, -1, 0], [0, 2, 0, -1], [-1, 0, 2, 0], [0, -1, 0, 2]]))


def test_rigid_strut_stiffness_default(s3):
    F = fem.assemble(s3)
    assert np.all(F.k_specific[:3] == fem.RIGID_STRUT_FACTOR * 140000.0)


def test_slack_cable_carries_nothing(tower):
    lengths = tower.cable_lengths()
    rl = 0.9 * lengths
    rl[0] = 1.05 * lengths[0]                       # C1 slack
    F = fem.assemble(tower.with_rest_lengths(rl))
    assert F.slack == ["C1"] and F.force[F.element_index("C1")] == 0.0
    Fb = fem.assemble(tower.with_rest_lengths(rl), bilateral=True)
    assert Fb.slack == [] and Fb.force[Fb.element_index("C1")] < 0     # the thesis's cables may push


# --------------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------------

def test_bad_input_errors(tower):
    with pytest.raises(ModelError, match="mass_model"):
        fem.assemble(tower, mass_model="lumped")
    with pytest.raises(ModelError, match="stiffness_model"):
        fem.assemble(tower, stiffness_model="secant")
    with pytest.raises(ModelError, match="positions"):
        fem.assemble(tower, positions=np.zeros((3, 3)))
    with pytest.raises(ModelError, match="strut_prestress"):
        fem.assemble(tower, strut_prestress=[1.0, 2.0])
    with pytest.raises(ModelError, match="node_masses"):
        fem.assemble(tower, node_masses={"99": 1.0})
    with pytest.raises(ModelError, match="mass of node '4' must be a finite number"):
        fem.assemble(tower, node_masses={"4": "heavy"})
    F = fem.assemble(tower)
    with pytest.raises(ModelError, match="placement vector"):
        fem.force_jacobians(F, [1, 0, 1])
    with pytest.raises(ModelError, match="no element named"):
        fem.force_jacobians(F, ["C99"])
    with pytest.raises(ModelError, match="output_scaling"):
        fem.modal_state_space(F, output_scaling="velocity")
    with pytest.raises(ModelError, match="damping ratios"):
        fem.modal_state_space(F, zeta=-0.1)


def test_manipulator_is_refused_with_reasons():
    man = catalog.load("manipulator")
    with pytest.raises(ModelError, match="C1.*no rest length"):
        fem.assemble(man)
    with pytest.raises(ModelError, match="platform 'upper'.*uniaxial"):
        fem.assemble(man.with_rest_lengths(0.95 * man.cable_lengths()))


def test_massless_dof_is_reported(tower):
    """Struts must have positive mass, so a real model always has M > 0; a singular M (here zeroed
    by hand) is refused with the DOF named."""
    F = fem.assemble(tower)
    M = F.M.copy()
    M[0, :] = M[:, 0] = 0.0
    with pytest.raises(ModelError, match="mass matrix is singular.*4.x"):
        fem.modes(dataclasses.replace(F, M=M))


def test_tilted_line_and_plane_joints_give_their_own_directions(s3):
    """ball_on_line leaves exactly its (world-frame) axis free; ball_on_plane the plane's two tangents."""
    line, plane = np.array([1.0, 1.0, 0.0]), np.array([0.0, 1.0, 2.0])
    joints = tuple(dataclasses.replace(j, axes=(tuple(line),)) if j.kind == "ball_on_line" else
                   dataclasses.replace(j, axes=(tuple(plane),)) if j.kind == "ball_on_plane" else j
                   for j in s3.joints)
    F = fem.assemble(dataclasses.replace(s3, joints=joints))
    k21, k31 = s3.node_index("21"), s3.node_index("31")
    t = F.basis[3 * k21:3 * k21 + 3, F.dof_names.index("21.t1")]
    np.testing.assert_allclose(t, line / np.linalg.norm(line), atol=1e-15)
    P = F.basis[3 * k31:3 * k31 + 3][:, [F.dof_names.index("31.t1"), F.dof_names.index("31.t2")]]
    np.testing.assert_allclose(P.T @ P, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(plane @ P, 0, atol=1e-15)


@pytest.mark.parametrize("name", ["tower", "s3-simplex", "planar"])
def test_force_jacobian_is_the_reduced_pin_jointed_equilibrium_matrix(name):
    """J_a (computed as the pin-jointed nodal equilibrium matrix of form finding reduced to the free DOF,
    T^T A) is Pi H of eqs. (7.14), (7.16) built from the thesis's literal operators. Exact 0/1 operators
    and the same unit vectors: round-off only."""
    F = fem.assemble(catalog.load(name))
    Ja, Js = fem.force_jacobians(F, np.ones(F.n_elements), np.ones(F.n_elements))
    PiH = fem.incidence_operator(F) @ fem.projection_matrix(F)       # the literal operators
    np.testing.assert_allclose(Ja, PiH, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(Js, Ja.T)
    # a subset of elements picks the same columns (S_a of eq. 7.18)
    Ja3, _ = fem.force_jacobians(F, [F.names[1], F.names[-1]])
    np.testing.assert_allclose(Ja3, PiH[:, [1, F.n_elements - 1]], rtol=0, atol=1e-15)


def test_bad_placement_and_damping_are_named(tower):
    F = fem.assemble(tower)
    with pytest.raises(ModelError, match="placement vector"):
        fem.force_jacobians(F, ["C1", 1])
    m = fem.modes(F)
    with pytest.raises(ModelError, match=r"one per kept mode \(18\), got 3"):
        fem.modal_damping(F, m, zeta=[0.01, 0.02, 0.03])
    np.testing.assert_allclose(np.diag(fem.modal_damping(F, m, zeta=[0.01])), 0.02 * m.omega)
