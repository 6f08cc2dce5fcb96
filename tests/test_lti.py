"""tensdrake.control.lti: loop assembly by names vs by matrices, the fast peak gain vs python-control's
linfnorm, stability and margins against independent computations."""

import control
import numpy as np
import pytest

from tensdrake.control import iff, laws, lti

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def _plant(seed=0, n=8, nw=3, nz=2, na=2, stable=True):
    """A random plant with named channels w*, u_*, z*, y_* (collocation by name only)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    if stable:
        A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    cables = [f"C{7 + i}" for i in range(na)]
    return control.ss(A, rng.normal(size=(n, nw + na)), rng.normal(size=(nz + na, n)),
                      0.1 * rng.normal(size=(nz + na, nw + na)),
                      inputs=[f"w_{i}" for i in range(nw)] + [f"u_{c}" for c in cables],
                      outputs=[f"z_{i}" for i in range(nz)] + [f"y_{c}" for c in cables], name="P"), cables


def _controller(cables, feedthrough):
    rng = np.random.default_rng(1)
    return control.ss(rng.normal(size=(3, 3)) - 3 * np.eye(3), rng.normal(size=(3, 2)), rng.normal(size=(2, 3)),
                      feedthrough * rng.normal(size=(2, 2)), inputs=[f"y_{c}" for c in reversed(cables)],
                      outputs=[f"u_{c}" for c in cables], name="K")   # inputs in the other order on purpose


def _same(ref, fast):
    w = np.logspace(-1, 2, 9)
    a, b = control.frequency_response(ref, w).complex, control.frequency_response(fast, w).complex
    assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(a))
    assert np.allclose(np.sort_complex(np.linalg.eigvals(ref.A)), np.sort_complex(np.linalg.eigvals(fast.A)))


def test_matrix_loop_equals_interconnect_by_names():
    """The matrix formula and control.interconnect's name matching give the same closed loop (round-off)."""
    P, cables = _plant()
    K = _controller(cables, 0.0)
    lp = lti.LoopPlant.from_ss(P)
    _same(lti.close_loop(P, K), control.ss(*lp.close(*lti.controller_matrices(K, lp.cables))))


def test_matrix_loop_solves_the_algebraic_loop_like_feedback():
    """A controller with feedthrough (the plant has some too): interconnect refuses the algebraic loop,
    control.feedback solves it; the matrix formula agrees with feedback."""
    P, cables = _plant()
    K = _controller(cables, 0.2)
    lp = lti.LoopPlant.from_ss(P)
    Km = lti.controller_matrices(K, lp.cables)
    # K as a map from all plant outputs to all plant inputs (zeros outside the y -> u block)
    nz, nw = len(lp.z), len(lp.w)
    Kfull = control.ss(Km[0], np.hstack([np.zeros((Km[0].shape[0], nz)), Km[1]]),
                       np.vstack([np.zeros((nw, Km[0].shape[0])), Km[2]]),
                       np.block([[np.zeros((nw, nz)), np.zeros((nw, 2))], [np.zeros((2, nz)), Km[3]]]))
    T = control.feedback(control.ss(P.A, P.B, P.C, P.D), Kfull, sign=1)
    ref = control.ss(T.A, np.asarray(T.B)[:, :nw], np.asarray(T.C)[:nz], np.asarray(T.D)[:nz, :nw])
    _same(ref, control.ss(*lp.close(*Km)))


@pytest.mark.parametrize("seed", range(6))
def test_peak_gain_equals_linfnorm(seed):
    """Stable and unstable random systems (L-infinity for both, as ab13dd): 1e-7 relative (ab13dd's
    tolerance is 1e-10; the zoom-and-parabola search is the looser of the two)."""
    P, _ = _plant(seed, n=12, stable=seed % 2 == 0)
    A, B, C, D = (np.asarray(m) for m in (P.A, P.B, P.C, P.D))
    # light damping makes sharp peaks, the hard case for a grid
    A = A - (0.98 * np.max(np.linalg.eigvals(A).real)) * np.eye(len(A)) if seed % 2 == 0 else A
    if np.any(np.abs(np.linalg.eigvals(A).real) < 1e-9):
        pytest.skip("a pole on the imaginary axis")
    peak, w = lti.peak_gain(A, B, C, D)
    ref, wref = control.linfnorm(control.ss(A, B, C, D))
    assert peak == pytest.approx(ref, rel=1e-7)
    assert np.linalg.svd(lti.FrequencyResponse(A, B, C, D)([w])[0], compute_uv=False)[0] == pytest.approx(peak)


def test_frequency_response_matches_python_control():
    P, _ = _plant(3, n=10, nw=4, nz=5)          # more outputs than inputs: the transposed solve
    A, B, C, D = (np.asarray(m) for m in (P.A, P.B, P.C, P.D))
    w = np.logspace(-2, 3, 40)
    ref = control.frequency_response(control.ss(A, B, C, D), w).complex.transpose(2, 0, 1)
    assert np.allclose(lti.FrequencyResponse(A, B, C, D)(w), ref, rtol=1e-10, atol=1e-12)


def test_stability_reports_the_unstable_poles():
    A = np.diag([-1.0, 0.5, 2.0])
    s = lti.stability(A)
    assert not s.stable and s.max_real == 2.0 and s.slowest_unstable == 0.5
    assert s.doubling_time_s == pytest.approx(np.log(2) / 2.0)
    assert lti.stability(np.diag([-1.0, -2.0])).stable
    assert not lti.stability(np.zeros((2, 2))).stable          # a marginal pole is not stable


def test_iff_on_a_single_mode_margins():
    """A single-mode IFF loop is passive (Re L = 0 on the undamped model: an infinite disk margin, 90 deg);
    behind the 5 Hz high-pass it has finite margins, and the disk margin agrees with python-control's
    disk_margins on the same grid."""
    Om, om, k = 2 * np.pi * 15, 2 * np.pi * 15 / 1.1, 1.2e5
    P0 = iff.single_mode_force_plant(Om, om, k)
    # give it a disturbance input and a performance output so it is a loop plant
    P = control.ss(P0.A, np.hstack([[[0.0], [1.0]], np.asarray(P0.B)]), np.vstack([[[0.0, 1.0]], np.asarray(P0.C)]),
                   [[0.0, 0.0], [0.0, float(np.asarray(P0.D)[0, 0])]], inputs=["w_1", "u_1"], outputs=["z_1", "y_1"])
    lp = lti.LoopPlant.from_ss(P)
    C = iff.iff_controller(iff.preumont_optimal_gain(Om, om), k, ["1"])
    w = np.logspace(-2, 6, 20001)
    assert lti.margins(lp, lti.controller_matrices(C, ["1"]), w).disk_gain_margin_dB > 100.0
    Km = lti.controller_matrices(laws.with_highpass(C), ["1"])
    m = lti.margins(lp, Km, w)
    L = control.ss(*lti.loop_transfer(lp, Km))
    dm, dgm, dpm = control.disk_margins(L, w)
    assert m.disk_gain_margin_dB == pytest.approx(dgm, rel=1e-6)       # python-control gives dB
    assert m.disk_phase_margin_deg == pytest.approx(dpm, rel=1e-6)
    assert 0.0 < m.disk_gain_margin_dB < 100.0 and 0.0 < m.disk_phase_margin_deg < 90.0
    assert m.phase_margin_deg >= m.disk_phase_margin_deg and m.gain_margin_dB >= m.disk_gain_margin_dB


def test_dvf_highpass_state_space_has_the_names_a_loop_needs():
    P, cables = _plant(4)
    K = laws.with_highpass(laws.dvf_controller(50.0, 1e3, cables))
    lti.close_loop(P, K)          # raises if a signal is missing
    with pytest.raises(lti.LoopError, match="lacks the signals"):
        lti.close_loop(P, laws.dvf_controller(50.0, [1e3, 1e3], ["C7", "X"]))
