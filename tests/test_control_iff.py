"""The IFF law (tensdrake.control.iff) and its filters against analytic truths."""

import control
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from tensdrake.control import filters, iff

OMEGA = 2 * np.pi * 15.0     # a 15 Hz mode with the active cable
omega = OMEGA / 1.1          # and with it removed (Omega / omega = 1.1)
K_A = 1.2e5                  # N/m, the cable's stiffness (the loop normaliser here)


def _damping(gain, highpass=False):
    """Smallest damping ratio of the oscillatory closed-loop poles of the single-mode loop."""
    P = iff.single_mode_force_plant(OMEGA, omega, k_a=K_A)
    C = iff.iff_controller(gain, K_A, ["1"])
    if highpass:
        C = C * filters.highpass(1, 5.0, 1.0, inputs=["y_1"], outputs=["y_1"])
    T = control.feedback(P, C, sign=1)      # u = C y: positive feedback (control/__init__.py)
    p = np.linalg.eigvals(np.asarray(T.A))
    p = p[np.abs(p.imag) > 1.0]
    return float(np.min(-p.real / np.abs(p)))


def _best(highpass=False):
    r = minimize_scalar(lambda lg: -_damping(10 ** lg, highpass), bounds=(0, 4), method="bounded",
                        options={"xatol": 1e-10})
    return -r.fun, 10 ** r.x


def test_preumont_maximum_damping_and_gain():
    """Found numerically on the truth model: xi_max = (Omega - omega)/(2 omega) at g = Omega sqrt(Omega/omega)
    (exact for this cubic; 1e-6 is the optimiser's resolution in g)."""
    xi, g = _best()
    assert xi == pytest.approx(iff.preumont_max_damping(OMEGA, omega), rel=1e-8)
    assert g == pytest.approx(iff.preumont_optimal_gain(OMEGA, omega), rel=1e-4)


def test_a_5hz_highpass_halves_the_reachable_damping_of_a_15hz_mode():
    """docs/design.md's claim: the sensor's 5 Hz second-order high-pass lowers the reachable damping of a
    15 Hz mode with Omega/omega = 1.1 to about half (measured 0.0235 of 0.05)."""
    xi_hp, _ = _best(highpass=True)
    assert 0.4 < xi_hp / iff.preumont_max_damping(OMEGA, omega) < 0.55


def test_thesis_sign_destabilises_and_ours_dissipates():
    """Erratum: eq. 3.30 (delta = -g/s y) with eq. 3.28's force output puts a pole in the right half-plane;
    the dissipative sign gives a stable loop whose actuator takes energy out: integral F d(delta)/dt >= 0."""
    P = iff.single_mode_force_plant(OMEGA, omega, k_a=K_A)
    g = iff.preumont_optimal_gain(OMEGA, omega)
    bad = control.feedback(P, iff.iff_controller(g, K_A, ["1"], convention="thesis"), sign=1)
    assert np.max(np.linalg.eigvals(np.asarray(bad.A)).real) > 0
    C = iff.iff_controller(g, K_A, ["1"])
    loop = control.feedback(P, C, sign=1)
    t = np.linspace(0, 1.0, 20001)
    # a free vibration from a displaced mass; the controller state (the stroke) starts at zero
    x0 = np.zeros(loop.nstates)
    x0[0] = 1e-3
    resp = control.initial_response(loop, t, x0)
    y = np.asarray(resp.outputs).ravel()
    u = (g / K_A) * np.cumsum(y) * (t[1] - t[0])              # the stroke, integral of (g/k) y
    u_dot = (g / K_A) * y
    work = np.cumsum(iff.power(y, u_dot)) * (t[1] - t[0])
    assert np.all(work >= -1e-12) and work[-1] > 0
    assert abs(y[-1]) < 2e-2 * abs(y).max()          # 5 % damping at 15 Hz: e^-4.7 after 1 s
    assert np.isfinite(u).all()


def test_controller_shape_names_and_multi_gain():
    C = iff.iff_controller([1.0, 2.0, 3.0], [10.0, 10.0, 20.0], ["7", "8", "9"])
    assert C.input_labels == ["y_7", "y_8", "y_9"] and C.output_labels == ["u_7", "u_8", "u_9"]
    s = 2j * np.pi * 3.0
    np.testing.assert_allclose(np.diag(C(s)), np.array([0.1, 0.2, 0.15]) / s, rtol=1e-12)
    assert np.allclose(C(s) - np.diag(np.diag(C(s))), 0)            # decentralised
    np.testing.assert_allclose(np.diag(iff.iff_controller(5.0, [1.0, 2.0])(s)), [5 / s, 2.5 / s])


@pytest.mark.parametrize("args, match", [((-1.0, 1.0), "gains"), ((np.nan, 1.0), "gains"),
                                         ((1.0, 0.0), "normalisers"), (([1.0, 2.0], [1.0] * 3), "3 loops")])
def test_bad_controller_settings_are_named(args, match):
    with pytest.raises(ValueError, match=match):
        iff.iff_controller(*args)
    with pytest.raises(ValueError, match="convention"):
        iff.iff_controller(1.0, 1.0, convention="positive")


def test_highpass_stroke_rate_and_base_filter_responses():
    hp = filters.highpass(2, corner_hz=5.0, zeta=1.0)
    w = 2 * np.pi * 5.0
    assert abs(hp(1e-6j)[0, 0]) < 1e-14                               # no DC
    assert abs(hp(2j * np.pi * 1e4)[0, 0]) == pytest.approx(1.0, abs=1e-5)
    assert hp(1j * w)[0, 0] == pytest.approx((1j * w) ** 2 / ((1j * w) ** 2 + 2 * w * 1j * w + w ** 2))
    assert hp(1j * w)[0, 1] == 0
    d = filters.stroke_rate(2, c=1e4)
    assert d(2j * np.pi)[0, 0] == pytest.approx(2j * np.pi * 1e4 / (2j * np.pi + 1e4))
    b = filters.base_filter(6, tau=1e-3)
    assert b(0)[2, 2] == pytest.approx(1.0) and b(1j / 1e-3)[0, 0] == pytest.approx(1 / (1j + 1) ** 2)
    for f, kw in ((filters.highpass, {"corner_hz": -5.0}), (filters.highpass, {"zeta": 0.0}),
                  (filters.stroke_rate, {"c": 0.0}), (filters.base_filter, {"tau": np.inf})):
        with pytest.raises(ValueError, match="positive"):
            f(1, **kw)
