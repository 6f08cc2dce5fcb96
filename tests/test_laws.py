"""The comparison laws (tensdrake.control.laws) against closed forms on the single-mode truth model
(iff.single_mode_force_plant: y/u = -k (s^2 + omega^2)/(s^2 + Omega^2)), connected as the package
connects every law: positive feedback, u = C y."""

import control
import numpy as np
import pytest

from tensdrake.control import iff, laws
from tensdrake.control.filters import highpass

OMEGA = 2 * np.pi * 15.0
omega = OMEGA / 1.1
K = 1.2e5      # N/m: the active cable's stiffness (plant) and the laws' normaliser


def _poles(C):
    P = iff.single_mode_force_plant(OMEGA, omega, k_a=K)
    return np.linalg.eigvals(np.asarray(control.feedback(P, C, sign=1).A))


def _match(found, expected, rtol):
    """Every expected root has a found pole within rtol (relative to its magnitude)."""
    for r in expected:
        assert np.min(np.abs(found - r)) <= rtol * abs(r), (r, found)


def test_dvf_is_a_damper_in_the_active_cable():
    """Without the roll-off the loop is s^2 + (g/k)(Omega^2 - omega^2) s + Omega^2: the poles stay at
    Omega and gain damping without bound. A roll-off 1e4 times above Omega moves them by ~1e-4 relative
    (the tolerance)."""
    for g in (10.0, 100.0, 1000.0):
        C = laws.dvf_controller(g, K, ["1"], bandwidth_hz=1e4 * OMEGA / (2 * np.pi))
        expected = np.roots([1.0, g / K * (OMEGA ** 2 - omega ** 2), OMEGA ** 2])
        p = _poles(C)
        _match(p, expected, 2e-4)
        assert np.all(p.real < 0)


def test_ppf_characteristic_equation_and_its_stability_limit():
    """(s^2 + 2 xi w_f s + w_f^2)(s^2 + Omega^2) = g w_f^2 (Omega^2 - omega^2), exactly (round-off 1e-9)."""
    wf, xi = OMEGA, 0.3
    for g in (0.1, 0.5, 0.9):
        C = laws.ppf_controller(g, K, wf / (2 * np.pi), ["1"], damping=xi)
        expected = np.roots(np.polyadd(np.polymul([1, 2 * xi * wf, wf ** 2], [1, 0, OMEGA ** 2]),
                                       [-g * wf ** 2 * (OMEGA ** 2 - omega ** 2)]))
        p = _poles(C)
        _match(p, expected, 1e-9)
        assert np.all(p.real < 0)
        assert np.min(-p.real / np.abs(p)) > 0.0


def test_laws_damp_with_their_sign_and_excite_with_the_other():
    """The sign each law is written with damps the mode; the same law with the opposite sign does not."""
    cases = [laws.dvf_controller(200.0, K, ["1"]), laws.ppf_controller(0.5, K, 15.0, ["1"]),
             iff.iff_controller(iff.preumont_optimal_gain(OMEGA, omega), K, ["1"])]
    for C in cases:
        assert np.max(_poles(C).real) < 0, C.name
        assert np.max(_poles(-C).real) > 0, C.name


def test_central_law_with_a_diagonal_matrix_is_decentralised_iff():
    g = np.array([1.0e3, 2.0e3, 3.0e3])
    ks = 1.79e5
    C = laws.central_controller(np.diag(g), ks, ["7", "8", "9"])
    I = iff.iff_controller(g, [ks] * 3, ["7", "8", "9"])
    w = np.logspace(0, 4, 7)
    assert np.allclose(C(1j * w[0]), I(1j * w[0]))
    assert np.allclose(control.frequency_response(C, w).complex, control.frequency_response(I, w).complex,
                       rtol=1e-12)
    assert list(C.input_labels) == list(I.input_labels) and list(C.output_labels) == list(I.output_labels)


def test_highpass_in_front_of_iff_is_a_band_pass_with_the_integrator_gone():
    """s^2/(s^2 + 2 zeta w s + w^2) g/(s k) = (g/k) s / (s^2 + 2 zeta w s + w^2): two states per loop."""
    g, k, fc, zeta = 70.0, 1.79e5, 5.0, 1.0
    Kh = laws.with_highpass(iff.iff_controller(g, [k] * 2, ["7", "8"]), fc, zeta)
    assert Kh.nstates == 4
    assert list(Kh.input_labels) == ["y_7", "y_8"] and list(Kh.output_labels) == ["u_7", "u_8"]
    wc = 2 * np.pi * fc
    for w in (0.3, 31.0, 3e3):
        s = 1j * w
        expected = (g / k) * s / (s ** 2 + 2 * zeta * wc * s + wc ** 2)
        G = Kh(s)
        assert G[0, 0] == pytest.approx(expected, rel=1e-9)
        assert abs(G[0, 1]) < 1e-12 * abs(expected)
    # a law without an integrator keeps all its states
    D = laws.dvf_controller(100.0, K, ["1"])
    assert laws.with_highpass(D).nstates == D.nstates + 2
    H = highpass(1, inputs=["y_1"], outputs=["y_1"])
    assert laws.with_highpass(D)(2j) == pytest.approx((D * H)(2j), rel=1e-10)


@pytest.mark.parametrize("call, text", [
    (lambda: laws.dvf_controller(-1.0, K), ">= 0"),
    (lambda: laws.dvf_controller(1.0, 0.0), "> 0"),
    (lambda: laws.dvf_controller([1.0, 2.0], [K] * 3), "2 values given for 3 loops"),
    (lambda: laws.dvf_controller(1.0, [K] * 3, ["7", "8"]), "3 values given for 2 loops"),
    (lambda: laws.ppf_controller(1.0, K, 15.0), "below 1"),
    (lambda: laws.ppf_controller(0.5, K, -15.0), "frequency"),
    (lambda: laws.central_controller(np.ones((2, 3)), 1.0), "square"),
    (lambda: laws.central_controller(np.eye(2), 1.0, ["7"]), "1 cable names for 2 loops"),
])
def test_bad_settings_are_named(call, text):
    with pytest.raises(ValueError, match=text):
        call()
