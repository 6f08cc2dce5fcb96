"""The appendix-B force law (tensdrake.cable_law) against independent truths: the thesis's printed
formulas, the springs-in-series rule written from compliances, round trips, limits and signs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from pydrake.autodiffutils import AutoDiffXd

from tensdrake import cable_law

# The chapter-8 manipulator's active cables (thesis ch. 8.1 / appendix B; catalog "manipulator").
K_S = 179e3        # N, specific stiffness (EA)
K_A = 11.86e6      # N/m, piezo stack
L_A00 = 0.061      # m, piezo rest length
L_PIEZO = 0.22407  # m, length of the manipulator's piezo cables at the home pose (kinematics)

positive = st.floats(min_value=1e-3, max_value=1e3)


def thesis_928(L0, k_s, k_a, l_a00):
    """Eq. 9.28 exactly as printed: k_s k_a / (k_s + k_a (L0 - l_a00))."""
    return k_s * k_a / (k_s + k_a * (L0 - l_a00))


def thesis_930(F, L, k_s, k_a, l_a00):
    """Eq. 9.30 exactly as printed: (k_s k_a L - F (k_s - k_a l_a00)) / (k_a (F + k_s))."""
    return (k_s * k_a * L - F * (k_s - k_a * l_a00)) / (k_a * (F + k_s))


# -- eq. 9.28: springs in series ------------------------------------------------------------------

@settings(max_examples=200, deadline=None)
@given(L0=st.floats(0.1, 2.0), frac=st.floats(0.0, 0.9), k_s=st.floats(1e2, 1e6), k_a=st.floats(1e4, 1e9))
def test_series_stiffness_is_springs_in_series(L0, frac, k_s, k_a):
    # Independent form: compliances add, 1/k = 1/k_a + l_c0/k_s (eq. 9.19 with l_c0 = L0 - l_a00).
    l_a00 = frac * L0
    k = cable_law.series_stiffness(L0, k_s, l_a00, 1.0 / k_a)
    expected = 1.0 / (1.0 / k_a + (L0 - l_a00) / k_s)
    assert k == pytest.approx(expected, rel=1e-12)  # rounding only: same quantity, two groupings
    assert k == pytest.approx(thesis_928(L0, k_s, k_a, l_a00), rel=1e-12)


def test_spool_limit_is_plain_cable():
    # A spool cable (c_a = 0, l_a00 = 0) is k_s / L0 exactly, and a piezo with k_a -> inf, l_a00 -> 0
    # converges to it (error ~ k_s / (k_a L0)).
    L0 = np.array([0.2, 0.5, 1.3])
    assert np.array_equal(cable_law.series_stiffness(L0, K_S), K_S / L0)
    for k_a in (1e9, 1e12, 1e15):
        k = cable_law.series_stiffness(L0, K_S, 0.0, 1.0 / k_a)
        assert np.allclose(k, K_S / L0, rtol=2 * K_S / (k_a * L0.min()))
    F = cable_law.tension(0.21, 0.3, 0.2, 0.0, 0.0, K_S, 17.0)
    assert F == pytest.approx(K_S * 0.01 / 0.2 + 17.0 * 0.3 / 0.2, rel=1e-14)


# -- eq. 9.29 / 9.30 / 9.31 -----------------------------------------------------------------------

@settings(max_examples=200, deadline=None)
@given(L=st.floats(0.1, 2.0), shrink=st.floats(1e-5, 0.05), delta=st.floats(-6e-5, 6e-5),
       k_a=st.floats(1e5, 1e9))
def test_rest_length_for_tension_inverts_the_elastic_force(L, shrink, delta, k_a):
    # Round trip L0 -> F (eq. 9.29 with 9.28) -> L0 (eq. 9.30, with stroke).
    L0 = L * (1.0 - shrink)
    c_a = 1.0 / k_a
    k = cable_law.series_stiffness(L0, K_S, L_A00 * 0.1, c_a)
    F = cable_law.elastic_force(L, L0, delta, k)
    back = cable_law.rest_length_for_tension(F, L, K_S, L_A00 * 0.1, c_a, delta)
    # The inverse loses ~ eps * L / shrink to cancellation in L - L0: absolute 1e-13 m is ample.
    assert back == pytest.approx(L0, abs=1e-13)


def test_rest_length_matches_thesis_930_as_printed():
    F = np.array([0.0, 10.0, 100.0, 500.0])
    ours = cable_law.rest_length_for_tension(F, L_PIEZO, K_S, L_A00, 1.0 / K_A)
    assert np.allclose(ours, thesis_930(F, L_PIEZO, K_S, K_A, L_A00), rtol=1e-14, atol=0)


def test_931_approximates_930_for_the_manipulator():
    """Eq. 9.31 vs 9.30 for the manipulator's piezo cables (k_s = 179e3 N, k_a = 11.86e6 N/m,
    l_a00 = 0.061 m, L = 0.224 m). The assumptions of eq. 9.32 hold (L / (F l_a00 / k_s) > 1000 up to
    500 N), and the rest length is right to 1.2e-4 relative at 100 N (5.8e-4 at 500 N). But the *tension* that 9.31's rest length
    produces in the real cable is ~26 % high at every load: the L0 error, F (l_a00 - k_s/k_a) / (F + k_s)
    (26 um at 100 N, half the +-60 um piezo stroke), times the stiffness k ~ 1.0e6 N/m. The
    simplification treats the 61 mm stack as cable, and k_a / k_c ~ 11 is not >> 1."""
    F = np.array([10.0, 100.0, 500.0])
    exact = thesis_930(F, L_PIEZO, K_S, K_A, L_A00)
    approx = cable_law.rest_length_for_tension_simplified(F, L_PIEZO, K_S)
    assert np.all(L_PIEZO / (F * L_A00 / K_S) > 1000.0)  # eq. 9.32 satisfied
    # independent closed form of the difference (9.30 - 9.31)
    assert np.allclose(exact - approx, F * (L_A00 - K_S / K_A) / (F + K_S), rtol=1e-9)
    rel_L0 = np.abs(approx - exact) / exact
    assert rel_L0[1] < 1.2e-4 and rel_L0[2] < 5.8e-4
    assert (exact - approx)[1] == pytest.approx(25.6e-6, rel=0.01)
    k_true = cable_law.series_stiffness(approx, K_S, L_A00, 1.0 / K_A)
    F_real = cable_law.elastic_force(L_PIEZO, approx, 0.0, k_true)
    tension_error = F_real / F - 1.0
    assert np.allclose(tension_error, 0.2576, atol=0.002)


# -- signs, damping, slack ------------------------------------------------------------------------

def test_positive_stroke_lowers_tension_by_k_per_metre():
    L0, L = 0.2, 0.2002
    args = dict(L_dot=0.0, L0=L0, delta_dot=0.0, k_s=K_S, b_s=17.0, l_a00=L_A00, c_a=1.0 / K_A)
    k = cable_law.series_stiffness(L0, K_S, L_A00, 1.0 / K_A)
    F0 = cable_law.tension(L=L, delta=0.0, **args)
    F1 = cable_law.tension(L=L, delta=10e-6, **args)
    assert F1 < F0
    assert F0 - F1 == pytest.approx(k * 10e-6, rel=1e-9)  # F = k (L - L0 - delta), eq. 9.27


def test_damping_acts_on_length_rate_minus_stroke_rate_only():
    L0, L, c_a, b_s = 0.2, 0.2002, 1.0 / K_A, 17.0
    base = cable_law.tension(L, 0.0, L0, 0.0, 0.0, K_S, b_s, L_A00, c_a)
    # equal cable and stroke rates: the passive segment does not move, no damping (eq. 9.38)
    assert cable_law.tension(L, 0.37, L0, 0.0, 0.37, K_S, b_s, L_A00, c_a) == pytest.approx(base, rel=1e-15)
    # otherwise b_s (dL/dt - d delta/dt) / (L0 - l_a00) (eq. 9.39)
    F = cable_law.tension(L, 0.1, L0, 0.0, -0.02, K_S, b_s, L_A00, c_a)
    assert F - base == pytest.approx(b_s * 0.12 / (L0 - L_A00), rel=1e-9)


def test_slack_is_exactly_zero_and_taut_never_pushes():
    L0 = 1.0
    L = np.array([0.9, 0.999999, 1.0, 1.001, 1.001])
    L_dot = np.array([0.0, 5.0, 0.0, 0.0, -100.0])  # last: damping exceeds the elastic force
    F = cable_law.tension(L, L_dot, L0, 0.0, 0.0, 1e3, 1.0)
    assert F[0] == 0.0 and F[1] == 0.0 and F[2] == 0.0 and F[4] == 0.0  # exact zeros (+-0.0)
    assert F[3] == pytest.approx(1.0, rel=1e-12)  # 1e3 * 1e-3 = 1 N; rounding of 1.001 - 1
    Fb = cable_law.tension(L, L_dot, L0, 0.0, 0.0, 1e3, 1.0, bilateral=True)
    assert Fb[0] == pytest.approx(-100.0, rel=1e-12)  # bilateral: a compressed cable pushes
    assert Fb[4] == pytest.approx(1.0 - 100.0, rel=1e-9)


def test_slack_by_stroke():
    # L > L0 but the stroke lengthens the stack beyond the stretch: slack.
    F = cable_law.tension(1.00001, 0.0, 1.0, 2e-5, 0.0, K_S, 0.0, L_A00, 1.0 / K_A)
    assert F == 0.0


def test_autodiff_flows_branch_free():
    # d tension / d L is k when taut and exactly 0 when slack, through the np.where of the law.
    L = np.array([AutoDiffXd(1.001, [1.0]), AutoDiffXd(0.999, [1.0])], dtype=object)
    F = cable_law.tension(L, 0.0, 1.0, 0.0, 0.0, 1e3, 1.0)
    assert F[0].value() == pytest.approx(1.0, rel=1e-9)
    assert F[0].derivatives()[0] == pytest.approx(1e3, rel=1e-14)
    assert F[1].value() == 0.0 and np.all(F[1].derivatives() == 0.0)


def test_rest_length_for_moving_tension_inverts_the_full_law():
    """Elastic + damping tension of a moving piezo cable: the rest length found gives the tension back."""
    k_s, b_s, l_a00, c_a = 179e3, 17.0, 0.061, 1 / 11.86e6
    L = np.array([0.22, 0.25, 0.3])
    L_dot = np.array([0.5, -0.3, 0.0])
    F = np.array([40.0, -5.0, 120.0])
    L0 = cable_law.rest_length_for_moving_tension(F, L, L_dot, k_s, b_s, l_a00, c_a)
    back = cable_law.tension(L, L_dot, L0, 0.0, 0.0, k_s, b_s, l_a00, c_a, bilateral=True)
    assert np.allclose(back, F, rtol=1e-12, atol=1e-9)
    # at rest it is eq. 9.30
    assert np.allclose(cable_law.rest_length_for_moving_tension(F, L, 0.0, k_s, b_s, l_a00, c_a),
                       cable_law.rest_length_for_tension(F, L, k_s, l_a00, c_a), rtol=1e-15)
