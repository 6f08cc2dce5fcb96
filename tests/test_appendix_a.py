"""Appendix A (eqs. 9.1-9.18) as the oracle of the FEM: the planar one-strut, two-cable structure.

Conventions compared (stated once here):
* K and C against (9.7) / (9.13) use ``stiffness_model="thesis"`` (k_s / l, current lengths, as
  eqs. 7.9 and 9.6 print them); with ``"tangent"`` (k_s / l0) they agree only at zero prestress.
* M against (9.8) uses ``mass_model="thesis"`` (eq. 7.8 as printed).
* B, C against (9.13): the thesis takes Phi = I, which is mass-normalised only if M = I, so the
  specific masses are chosen to give M = I. Its C has no Omega^-1 (``output_scaling="appendix-a"``);
  eq. (7.21)'s C (the element force) is C(9.13) Omega^-1, also checked.
* State order: ours is x = [Omega alpha; alpha_dot] (eq. 7.20, blocks); the thesis's Gramian indices
  (W)_11 = (W)_22 (mode 1), (W)_33 = (W)_44 (mode 2) are per mode, i.e. our states (0, 2) and (1, 3).

Erratum: eq. (9.10) prints d_Lambda with +(m_b + 4 sqrt2 m_c) Delta l a; (9.7)/(9.8) give minus.
"""

import math

import control
import numpy as np
import pytest
import scipy.linalg

from tensdrake import catalog, fem

SQ2 = math.sqrt(2.0)
A_LEN, KB, KC = 1.3, 2.0e4, 1.5e3      # a (m), k_s^b, k_s^c (N): arbitrary, not round, not equal
MC = 0.01                               # m_s^c (kg/m)


def strut_mass_for_unit_M(dl, a=A_LEN, mc=MC):
    """m_s^b with 2 [a m_b + 2 m_c (sqrt2 a - dl)] = 1, i.e. M = I under (9.8)."""
    return (0.5 - 2.0 * mc * (SQ2 * a - dl)) / a


def build(dl, mb=None, a=A_LEN, mass_model="thesis", stiffness_model="thesis"):
    mb = strut_mass_for_unit_M(dl, a) if mb is None else mb
    model = catalog.planar(a=a, cable_contraction=dl, strut_stiffness=KB, cable_stiffness=KC,
                           strut_specific_mass=mb, cable_specific_mass=MC)
    return fem.assemble(model, mass_model=mass_model, stiffness_model=stiffness_model), mb


def K_97(dl, a=A_LEN):
    c = SQ2 * KC / (2 * a) * (dl / (SQ2 * a - dl) + 1.0)
    return np.diag([c, KB / a + c])


def M_98(dl, mb, a=A_LEN):
    return 2.0 * (a * mb + 2.0 * MC * (SQ2 * a - dl)) * np.eye(2)


def d_lambda(dl, mb, a=A_LEN, printed=False):
    """Eq. (9.10): printed=True as printed (+ middle term), else the form consistent with (9.7)/(9.8)."""
    sign = 1.0 if printed else -1.0
    return 2 * SQ2 * a * ((SQ2 * mb + 4 * MC) * a ** 2 + sign * (mb + 4 * SQ2 * MC) * dl * a + 2 * dl ** 2 * MC)


def Lambda_99(dl, mb, a=A_LEN, printed=False):
    d = d_lambda(dl, mb, a, printed)
    return np.array([SQ2 * a * KC, SQ2 * a * KC + KB * (2 * a - SQ2 * dl)]) / d


DLS = [0.0, 0.013, 0.2]   # Delta l_0^c: none, 1 %, and a large contraction (m)


@pytest.mark.parametrize("dl", DLS)
def test_incidence_and_projection_vectors_are_eqs_9_1_to_9_4(dl):
    F, _ = build(dl)
    Pi = np.zeros((2, 12))
    Pi[:, 2:4] = Pi[:, 6:8] = Pi[:, 10:12] = np.eye(2)
    assert np.array_equal(fem.incidence_operator(F), Pi)            # exact 0/1
    h = fem.projection_matrix(F).T[np.arange(3)[:, None], np.arange(3)[:, None] * 4 + np.arange(4)]
    s = SQ2 / 2
    expected = np.array([[0, -1, 0, 1], [-s, -s, s, s], [s, -s, -s, s]])
    np.testing.assert_allclose(h, expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("dl", DLS)
def test_K_is_eq_9_7_and_M_is_eq_9_8(dl):
    F, mb = build(dl, mb=0.37)          # any masses for K, M themselves
    np.testing.assert_allclose(F.K, K_97(dl), rtol=1e-12, atol=0)
    np.testing.assert_allclose(F.M, M_98(dl, mb), rtol=1e-12, atol=0)
    # The literal Pi/Psi assembly (eqs. 7.3-7.4) is the same matrix.
    np.testing.assert_allclose(fem.assemble_literal(F, "K"), F.K, rtol=1e-13, atol=0)
    np.testing.assert_allclose(fem.assemble_literal(F, "M"), F.M, rtol=1e-13, atol=0)


def test_tangent_stiffness_differs_from_9_7_by_the_strain_only():
    """With k_s / l0 (exact derivative of 7.10) the cable material term is larger by l / l0."""
    dl = 0.2
    Ft, _ = build(dl, stiffness_model="tangent")
    l, l0 = SQ2 * A_LEN, SQ2 * A_LEN - dl
    extra = 2 * 0.5 * (KC / l0 - KC / l)    # two cables, n_x^2 = n_y^2 = 1/2
    np.testing.assert_allclose(Ft.K - K_97(dl), extra * np.eye(2), rtol=1e-12, atol=1e-9)
    F0, _ = build(0.0, stiffness_model="tangent")
    np.testing.assert_allclose(F0.K, K_97(0.0), rtol=1e-12)


@pytest.mark.parametrize("dl", DLS)
def test_spectral_matrix_is_eq_9_9_with_the_corrected_d_lambda(dl):
    F, mb = build(dl, mb=0.37)
    m = fem.modes(F)
    np.testing.assert_allclose(m.omega ** 2, Lambda_99(dl, mb), rtol=1e-12)
    # Phi = I up to the mass normalisation (M = c I here): Phi = I / sqrt(c).
    np.testing.assert_allclose(m.Phi, np.eye(2) / math.sqrt(F.M[0, 0]), rtol=1e-12, atol=1e-15)


def test_printed_d_lambda_9_10_has_a_sign_error():
    """As printed, (9.10) gives d_Lambda larger by 4 sqrt2 a^2 (m_b + 4 sqrt2 m_c) Delta l: the
    eigenvalues are then wrong whenever Delta l != 0, and right at Delta l = 0."""
    mb = 0.37
    for dl in (0.013, 0.2):
        F, _ = build(dl, mb=mb)
        lam = fem.modes(F).omega ** 2
        gap = d_lambda(dl, mb, printed=True) - d_lambda(dl, mb)
        assert gap == pytest.approx(4 * SQ2 * A_LEN ** 2 * (mb + 4 * SQ2 * MC) * dl, rel=1e-12)
        wrong = Lambda_99(dl, mb, printed=True)
        np.testing.assert_allclose(wrong / lam, d_lambda(dl, mb) / d_lambda(dl, mb, printed=True), rtol=1e-12)
        assert np.all(np.abs(wrong / lam - 1.0) > 1e-3)         # off by far more than round-off
    F, _ = build(0.0, mb=mb)
    np.testing.assert_allclose(Lambda_99(0.0, mb, printed=True), fem.modes(F).omega ** 2, rtol=1e-12)


@pytest.mark.parametrize("dl", DLS)
def test_B_and_C_are_eq_9_13(dl):
    """M = I (masses chosen), Phi = I, all three elements actuated and sensed (9.12)."""
    F, _ = build(dl)
    np.testing.assert_allclose(F.M, np.eye(2), rtol=1e-12)
    a = s = [1, 1, 1]
    sys = fem.modal_state_space(F, a, s, zeta=0.01, output_scaling="appendix-a")
    B = SQ2 / 2 * np.array([[0, 0, 0], [0, 0, 0], [0, 1, -1], [SQ2, 1, 1]])
    C = 1 / (2 * A_LEN) * np.array([[0, 2 * KB, 0, 0], [KC, KC, 0, 0], [-KC, KC, 0, 0]])
    np.testing.assert_allclose(sys.B, B, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sys.C, C, rtol=1e-12, atol=1e-12)
    assert sys.input_labels == ["e1", "e2", "e3"] and sys.output_labels == ["e1", "e2", "e3"]
    # Eq. (7.21)'s C is the force output: C(9.13) Omega^-1.
    om = fem.modes(F).omega
    sys_f = fem.modal_state_space(F, a, s, zeta=0.01)
    np.testing.assert_allclose(sys_f.C[:, :2], C[:, :2] / om, rtol=1e-12, atol=1e-12)


def test_C_with_free_lengths_scales_cable_rows_by_l_over_l0():
    """(7.11)-(7.12) use the free length l0; (9.6)/(9.13) the current length l. At Delta l = 0 they agree."""
    dl = 0.2
    Ft, _ = build(dl, stiffness_model="tangent")
    Fh, _ = build(dl)
    Ct = fem.modal_state_space(Ft, [1, 1, 1], [1, 1, 1], zeta=0.01, output_scaling="appendix-a").C
    Ch = fem.modal_state_space(Fh, [1, 1, 1], [1, 1, 1], zeta=0.01, output_scaling="appendix-a").C
    ratio = SQ2 * A_LEN / (SQ2 * A_LEN - dl)
    # Phi differs too (tangent K != thesis K, but M = I for both and K diagonal, so Phi = I in both).
    np.testing.assert_allclose(Ct[1:], Ch[1:] * ratio, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(Ct[0], Ch[0], rtol=1e-12, atol=1e-12)


def _gramians(sys):
    Wc = scipy.linalg.solve_continuous_lyapunov(sys.A, -sys.B @ sys.B.T)
    Wo = control.gram(sys, "o")      # slycot: a second solver
    return Wc, np.asarray(Wo)


@pytest.mark.parametrize("dl", [0.0, 0.2])
@pytest.mark.parametrize("zetas", [(0.01, 0.02), (0.002, 0.001)])
def test_gramians_are_eqs_9_14_and_9_15(dl, zetas):
    """W_c: with modal damping each mode's block is exactly b^2 / (4 zeta Omega) I (the 2x2 Lyapunov
    equation of one mode in the balanced modal form), and the blocks of different modes vanish here
    because B B^T couples them by 0 * 1 + s^2 - s^2 = 0 (all elements placed): (9.14) is exact, to the
    solver round-off (1e-9).
    W_o: the output reads the first state only (C = [c, 0]); solving the 2x2 equation by hand gives
    the block c^2 / (4 zeta Omega) [[1 + 4 zeta^2, 2 zeta], [2 zeta, 1]], so (9.15) is the diagonal
    form with relative error 4 zeta^2 on (W_o)_11 and 2 zeta off the diagonal: checked against that
    closed form to 1e-9, and against (9.15) to 4 zeta^2 (diagonal) / 2 zeta (off-diagonal)."""
    F, mb = build(dl)
    z1, z2 = zetas
    sys = fem.modal_state_space(F, [1, 1, 1], [1, 1, 1], zeta=list(zetas), output_scaling="appendix-a")
    Wc, Wo = _gramians(sys)
    d = d_lambda(dl, mb)
    lam2 = SQ2 * A_LEN * KC + KB * (2 * A_LEN - SQ2 * dl)
    wc = [1 / (4 * z1) * math.sqrt(d / (SQ2 * A_LEN * KC)), 1 / (2 * z2) * math.sqrt(d / lam2)]
    wo = [KC ** 2 / (8 * z1 * A_LEN ** 2) * math.sqrt(d / (SQ2 * A_LEN * KC)),
          (2 * KB ** 2 + KC ** 2) / (8 * z2 * A_LEN ** 2) * math.sqrt(d / lam2)]
    np.testing.assert_allclose(Wc, np.diag([wc[0], wc[1], wc[0], wc[1]]), rtol=1e-9, atol=1e-9 * max(wc))
    exact_o = np.zeros((4, 4))
    for i, (w, z) in enumerate(zip(wo, zetas)):
        exact_o[np.ix_([i, i + 2], [i, i + 2])] = w * np.array([[1 + 4 * z ** 2, 2 * z], [2 * z, 1]])
    np.testing.assert_allclose(Wo, exact_o, rtol=1e-9, atol=1e-9 * max(wo))
    zmax = max(zetas)
    np.testing.assert_allclose(np.diag(Wo), [wo[0], wo[1], wo[0], wo[1]], rtol=4 * zmax ** 2 + 1e-9)
    off = Wo - np.diag(np.diag(Wo))
    assert np.all(np.abs(off) <= 2 * zmax * max(wo) * (1 + 1e-9))
    # Ratio formulas (9.16)-(9.18).
    z, kappa, eta = z1 / z2, KB / KC, dl / (SQ2 * A_LEN)
    root = math.sqrt(1 + SQ2 * kappa * (1 - eta))
    assert Wc[1, 1] / Wc[0, 0] == pytest.approx(2 * z / root, rel=1e-9)
    assert Wo[3, 3] / Wo[2, 2] == pytest.approx((2 * kappa ** 2 + 1) * z / root, rel=1e-9)   # the exact (1, 1) entries
    if dl > 0:   # the printed d_Lambda would not give the Lyapunov solution
        assert wc[0] * math.sqrt(d_lambda(dl, mb, printed=True) / d) / Wc[0, 0] - 1 > 1e-3


@pytest.mark.parametrize("zeta", [1e-2, 1e-3])
def test_diagonal_gramian_approximation_with_one_cable(zeta):
    """One actuator (cable e2) couples the modes: the exact Gramian gets off-diagonal blocks. The diagonal
    blocks stay exactly b_i^2 / (4 zeta Omega_i) (modal damping decouples A); the off-diagonal
    coupling, relative to sqrt(W_ii W_kk), is O(zeta Omega / |Omega_1 - Omega_2|): it must be below
    8 zeta Omega_2 / |Omega_2 - Omega_1| (a bound a factor ~ 2 above the one-term estimate) and shrink
    in proportion to zeta."""
    F, _ = build(0.2)
    sys = fem.modal_state_space(F, ["e2"], ["e2"], zeta=zeta)
    Wc, _ = _gramians(sys)
    om = fem.modes(F).omega
    b = sys.B[2:, 0]
    np.testing.assert_allclose(np.diag(Wc), np.tile(b ** 2 / (4 * zeta * om), 2), rtol=1e-8)
    coupling = abs(Wc[0, 1]) + abs(Wc[0, 3]) + abs(Wc[2, 1]) + abs(Wc[2, 3])
    rel = coupling / math.sqrt(Wc[0, 0] * Wc[1, 1])
    assert rel < 8 * zeta * om[1] / (om[1] - om[0])
    sys10 = fem.modal_state_space(F, ["e2"], ["e2"], zeta=zeta / 10)
    Wc10, _ = _gramians(sys10)
    rel10 = (abs(Wc10[0, 1]) + abs(Wc10[0, 3]) + abs(Wc10[2, 1]) + abs(Wc10[2, 3])) / math.sqrt(Wc10[0, 0] * Wc10[1, 1])
    assert rel10 == pytest.approx(rel / 10, rel=0.05)
