"""Modal tools: frequencies from A, modal strain energy, transmission zeros, Preumont's IFF result."""

import math

import control
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from tensdrake import catalog, fem, modal
from tensdrake.model import Cable, Joint, ModelError, Node, Strut, Tensegrity


def chain(k1, k2, k3, m1, m2, L=1.0):
    """2-DOF spring-mass chain ground -k1- m1 -k2- m2 -k3- ground along x, as a planar FEM model: the
    masses sit on the ends of two stiff struts hinged to the world 1 m above (y), so x is free (a
    pendulum, no stiffness without gravity) and y is the struts' axial DOF (kHz modes, decoupled).
    Cables at their rest lengths (no prestress): K_x is exactly the chain's. Strut masses 1e-9 kg."""
    nodes = (Node("A", (0, 0, 0)), Node("P1", (L, 0, 0)), Node("P2", (2 * L, 0, 0)), Node("B", (3 * L, 0, 0)),
             Node("Q1", (L, 1, 0)), Node("Q2", (2 * L, 1, 0)))
    struts = tuple(Strut(f"S{i}", (f"P{i}", f"Q{i}"), diameter=0.01, mass=1e-9, axial_stiffness=1e9)
                   for i in (1, 2))
    cables = tuple(Cable(f"C{i}", ends, specific_stiffness=k * L, rest_length=L)
                   for i, (ends, k) in enumerate(((("A", "P1"), k1), (("P1", "P2"), k2), (("P2", "B"), k3)), 1))
    joints = tuple(Joint(f"J{i}", "revolute", child=f"S{i}", node=f"Q{i}", axes=((0, 0, 1.0),)) for i in (1, 2))
    model = Tensegrity("chain", nodes, struts, cables, joints=joints, gravity=(0, 0, 0), planar=True)
    return fem.assemble(model, node_masses={"P1": m1, "P2": m2})


K1, K2, K3, M1, M2 = 1000.0, 100.0, 500.0, 1.0, 0.005     # modes ~33 and ~346 rad/s: ratio 10.5


@pytest.fixture(scope="module")
def ch():
    F = chain(K1, K2, K3, M1, M2)
    m = fem.modes(F)
    Ka = fem.active_stiffness(F, ["C2"])
    return F, m, Ka, modal.transmission_zeros(F.K, F.M, Ka)


def test_chain_poles_and_zeros_are_the_analytic_ones(ch):
    F, m, Ka, w = ch
    K = np.array([[K1 + K2, -K2], [-K2, K2 + K3]])
    Mi = np.diag(np.array([M1, M2]) ** -0.5)
    lam = np.linalg.eigvalsh(Mi @ K @ Mi)
    # The struts add m_s / 3 = 3e-10 kg to each mass (consistent mass): 7e-8 of m2, 3e-8 in frequency.
    np.testing.assert_allclose(m.omega[:2], np.sqrt(lam), rtol=2e-7)
    # Active element C2 removed: m1 on k1 and m2 on k3, separately.
    np.testing.assert_allclose(w[:2], [math.sqrt(K1 / M1), math.sqrt(K3 / M2)], rtol=2e-7)
    # Interlacing of the collocated loop: omega_1 < Omega_1 < omega_2 < Omega_2.
    assert w[0] < m.omega[0] < w[1] < m.omega[1]


def test_zeros_of_the_iff_plant_are_the_removed_element_frequencies(ch):
    """Second formulation: the invariant zeros of the stroke -> force state space (FEM modal model,
    undamped) are +-j omega_i of eq. (3.17)."""
    F, m, Ka, w = ch
    z = modal.system_zeros(fem.iff_plant(F, ["C2"], zeta=0.0))
    np.testing.assert_allclose(np.abs(z.real), 0, atol=1e-6 * np.abs(z).max())
    np.testing.assert_allclose(np.sort(z.imag[z.imag > 0]), w, rtol=1e-8)


def test_mimo_zeros_on_the_tower():
    """Three active cables of the tower: MIMO invariant zeros = frequencies of K - K_a (eq. 3.17)."""
    F = fem.assemble(catalog.load("tower"))
    active = ["C2", "C8", "C13"]
    w = modal.transmission_zeros(F.K, F.M, fem.active_stiffness(F, active))
    z = modal.system_zeros(fem.iff_plant(F, active, zeta=0.0))
    zi = np.sort(z.imag[z.imag > 0])
    assert zi.size == w.size == 18
    np.testing.assert_allclose(zi, w, rtol=1e-7)
    # Interlacing holds mode by mode for a rank-3 removal only in the weak sense: omega_i <= Omega_i.
    assert np.all(w <= fem.modes(F).omega * (1 + 1e-12))


def test_strain_energy_fraction_from_element_elongations(ch):
    """nu_i from K_a against the element's own energy: k (h . phi_nodes)^2 / Omega_i^2."""
    F, m, Ka, w = ch
    nu = modal.strain_energy_fractions(Ka, F.K, m.Phi)
    e = F.element_index("C2")
    a, b = F.nodes[e]
    u = (F.basis @ m.Phi).reshape(len(F.model.nodes), 2, -1)
    elong = np.einsum("d,dm->m", F.direction[e], u[b] - u[a])
    np.testing.assert_allclose(nu, F.gain[e] * elong ** 2 / m.omega ** 2, rtol=1e-10, atol=1e-14)
    assert np.all((nu >= 0) & (nu <= 1))


def test_preumont_strain_energy_relation(ch):
    """Preumont: Omega_i^2 - omega_i^2 ~ nu_i Omega_i^2 for well-separated modes (eq. 3.29 with one
    mode). For the top mode the neglected term is the lower mode's dynamics, ~(Omega_1/Omega_2)^2
    ~ 1 %; for the bottom mode the upper mode adds its static share nu_2 to the feedthrough
    (eq. 3.29's sum over i > m), so nu_1 = (1 - nu_2)(1 - omega_1^2 / Omega_1^2) to ~1 %, while the plain
    relation is off by about nu_2 / (1 - nu_2) (checked to show it)."""
    F, m, Ka, w = ch
    nu = modal.strain_energy_fractions(Ka, F.K, m.Phi)[:2]
    approx = 1 - w[:2] ** 2 / m.omega[:2] ** 2
    assert nu[1] == pytest.approx(approx[1], rel=0.01)
    assert nu[0] == pytest.approx((1 - nu[1]) * approx[0], rel=0.01)
    assert approx[0] / nu[0] - 1 == pytest.approx(nu[1] / (1 - nu[1]), rel=0.05)


def _closed_loop_poles(plant, g, k, sign=1.0):
    """IFF delta = sign (g / (k s)) y around the stroke -> tension plant: augment the integrator."""
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    Acl = np.block([[A, sign * B * g / k], [C, sign * D * g / k]])
    return np.linalg.eigvals(Acl)


def _max_damping(plant, k, lo, hi):
    """Max over g of the damping of the closed-loop pole branch between lo and hi (rad/s)."""
    def neg(lg):
        p = _closed_loop_poles(plant, 10 ** lg, k)
        sel = p[(p.imag > 0) & (np.abs(p) > lo) & (np.abs(p) < hi)]
        return -np.max(-sel.real / np.abs(sel))
    grid = np.linspace(0, 5, 121)
    vals = [neg(x) for x in grid]
    j = int(np.argmin(vals))
    r = minimize_scalar(neg, bracket=(grid[j - 1], grid[j], grid[j + 1]))
    return -r.fun, 10 ** r.x


def test_iff_root_locus_reaches_preumonts_maximum_damping(ch):
    """Root locus of delta = (g / (k s)) y on the FEM state space, maximised over g numerically,
    against xi_max = (Omega - omega) / (2 omega) at g = Omega sqrt(Omega / omega). Top mode: directly
    (1 % for xi and g: the lower mode's dynamic share). Bottom mode: xi to 1 %; the gain is scaled by
    the upper mode's static share, g = g_formula / (1 - nu_2) (the loop gain is (1 - nu_2) g), to 2 %
    (the optimum is flat in g)."""
    F, m, Ka, w = ch
    plant = fem.iff_plant(F, ["C2"], zeta=0.0)
    k = F.gain[F.element_index("C2")]
    nu = modal.strain_energy_fractions(Ka, F.K, m.Phi)
    xi2, g2 = _max_damping(plant, k, 0.5 * w[1], 1.5 * m.omega[1])
    xi2_f, g2_f = modal.single_mode_iff_optimum(m.omega[1], w[1])
    assert xi2 == pytest.approx(xi2_f, rel=0.01) and g2 == pytest.approx(g2_f, rel=0.01)
    xi1, g1 = _max_damping(plant, k, 0.5 * w[0], 1.5 * m.omega[0])
    xi1_f, g1_f = modal.single_mode_iff_optimum(m.omega[0], w[0])
    assert xi1 == pytest.approx(xi1_f, rel=0.01)
    assert g1 == pytest.approx(g1_f / (1 - nu[1]), rel=0.02)
    # All closed-loop poles stay stable along the locus (collocated, dissipative).
    for g in (1.0, g1, g2, 1e4):
        assert np.all(_closed_loop_poles(plant, g, k).real < 1e-9 * g)


def test_thesis_iff_sign_3_30_destabilises(ch):
    """Eq. (3.30), delta = -(g/s) y, with eq. (3.28)'s y = K_a (b^T x - delta) (our convention too)
    puts the poles in the right half plane; the dissipative law is delta = +(g/(K_a s)) y."""
    F, m, Ka, w = ch
    plant = fem.iff_plant(F, ["C2"], zeta=0.0)
    k = F.gain[F.element_index("C2")]
    assert np.max(_closed_loop_poles(plant, 30.0, k, sign=-1.0).real) > 0.1
    assert np.max(_closed_loop_poles(plant, 30.0, k, sign=+1.0).real) < 1e-9


# --------------------------------------------------------------------------------------------------
# Frequencies and damping from a state matrix
# --------------------------------------------------------------------------------------------------

def test_modes_from_a_known_state_matrix():
    wn, z = np.array([3.0, 10.0, 40.0]), np.array([0.01, 0.2, 0.7])
    blocks = [np.array([[0, 1], [-w ** 2, -2 * zz * w]]) for w, zz in zip(wn, z)]
    A = np.zeros((8, 8))
    for i, b in enumerate(blocks):
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = b
    A[6, 6] = 0.0          # a rigid/integrator state
    A[7, 7] = -5.0         # a filter pole
    T = np.random.default_rng(1).normal(size=(8, 8))
    out = modal.modal_analysis(T @ A @ np.linalg.inv(T), 4)   # any state basis
    np.testing.assert_allclose(out.frequencies_Hz * 2 * np.pi, wn, rtol=1e-9)
    np.testing.assert_allclose(out.damping_ratios, z, rtol=1e-8)
    # the integrator (0) and the filter pole (-5) make one excluded "mode" of the 4
    assert out.excluded_modes == 1 and len(out.excluded_eigenvalues) == 2


def test_modes_from_the_fem_state_space_match_the_fem(ch):
    """The tower with cable damping (b_s = 10 N s): the FEM's modal state space A gives back
    Omega_i and zeta_i = (Phi^T C Phi)_ii / (2 Omega_i) for the underdamped modes; the overdamped ones
    (zeta > 1: the soft cable modes, b_s is large) are two real eigenvalues each, excluded."""
    F = fem.assemble(catalog.load("tower"))
    m = fem.modes(F)
    sys = fem.modal_state_space(F, m=m)
    info = fem.fem_modes(F.model)
    zeta = np.array(info["damping_ratios"])
    out = modal.modal_analysis(sys.A)
    under = zeta < 1
    osc = out.eigenvalues.imag > 0
    np.testing.assert_allclose(np.sort(np.abs(out.eigenvalues[osc])), m.omega[under], rtol=1e-8)
    np.testing.assert_allclose(out.damping_ratios[osc], zeta[under][np.argsort(m.omega[under])], rtol=1e-8)
    # overdamped modes are reported from their real eigenvalue pairs (zeta >= 1), none excluded
    assert out.excluded_modes == 0 and int(np.sum(~osc)) == int(np.sum(~under))
    assert np.all(out.damping_ratios[~osc] >= 1.0)


def test_bad_input():
    with pytest.raises(ModelError, match="square"):
        modal.modal_analysis(np.zeros((2, 3)))
    with pytest.raises(ModelError, match="NaN or infinite"):
        modal.modal_analysis(np.full((2, 2), np.nan))
    with pytest.raises(ModelError, match="omega < Omega"):
        modal.single_mode_iff_optimum(1.0, 2.0)
    with pytest.raises(ModelError, match="rigid mode"):
        modal.strain_energy_fractions(np.eye(2), np.zeros((2, 2)), np.eye(2))
    with pytest.raises(ModelError, match="as many inputs as outputs"):
        modal.system_zeros(control.ss(-np.eye(2), np.ones((2, 1)), np.ones((2, 2)), np.zeros((2, 1))))
