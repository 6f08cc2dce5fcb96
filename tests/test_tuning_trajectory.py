"""The trajectory stroke of a loop law (tensdrake.control.tuning.trajectory_strokes) and the tuning
constraint on it: the part of "gains that hold in the nonlinear run" that the feedback set-up's collapse
comes from (README, station section)."""

import control
import numpy as np
import pytest

from tensdrake.control import tuning
from tensdrake.control.tuning import LoopTensions, Problem, SingleIFF, TuningError

K_S = 179e3            # N, the normaliser (Table 17)
OMEGA, omega = 2 * np.pi * 50.0, 2 * np.pi * 40.0


def _problem():
    """One collocated loop on Preumont's two-frequency oscillator (stable under IFF at every gain, with or
    without the 5 Hz high-pass), with a force disturbance w and the velocity z."""
    k_a = 1e6
    A = np.array([[0.0, 1.0], [-OMEGA ** 2, 0.0]])
    B = np.array([[0.0, 0.0], [1.0, OMEGA ** 2 - omega ** 2]])
    C = np.array([[0.0, 1.0], [k_a, 0.0]])
    D = np.array([[0.0, 0.0], [0.0, -k_a]])
    P = control.ss(A, B, C, D, inputs=["w_1", "u_C7"], outputs=["z_1", "y_C7"])
    return Problem.from_statespaces([P], [0.0], K_S, k_a)


def test_a_tension_ramp_gives_the_analytic_stroke():
    """IFF behind the 2nd-order high-pass (zeta = 1, corner w_c) on F = a t from rest: the stroke is
    (g a / (k_s w_c^2)) (1 - e^(-w_c t) (1 + w_c t)) (inverse Laplace of g a / (k_s s (s + w_c)^2)),
    so a steady tension rate leaves a constant stroke (g / k_s) dF/dt / w_c^2. python-control's
    simulation interpolates the input linearly: exact for a ramp, to round-off (1e-9 relative)."""
    pr = _problem()
    law = SingleIFF(pr, highpass=True, corner_hz=5.0)
    t = np.linspace(0.0, 1.0, 1001)
    a, g, wc = 250.0, 70.0, 2 * np.pi * 5.0
    s = tuning.trajectory_strokes(law, [g], LoopTensions(t, (a * t)[:, None], ["C7"]))
    truth = g * a / (K_S * wc ** 2) * (1.0 - np.exp(-wc * t) * (1.0 + wc * t))
    assert np.abs(s[:, 0] - truth).max() < 1e-9 * np.abs(truth).max()
    # without the high-pass the integrator keeps the tension's integral: g a t^2 / (2 k_s)
    s0 = tuning.trajectory_strokes(SingleIFF(pr), [g], LoopTensions(t, (a * t)[:, None], ["C7"]))
    assert np.abs(s0[:, 0] - g * a * t ** 2 / (2 * K_S)).max() < 1e-9 * g * a / (2 * K_S)


def test_the_tuned_gain_keeps_the_trajectory_stroke_within_its_limit():
    """A tension pulse like the mid cables' at the cycle's peak (40 N over 0.1 s). The stroke is linear in
    the gain, so the largest admissible single gain is limit / (stroke at g = 1) exactly: the constrained
    search returns it (to the bisection's 1e-4 in log10, 2.3e-4 relative) when the unconstrained optimum
    lies above it, and the optimum itself when the limit is loose."""
    pr = _problem()
    law = SingleIFF(pr, highpass=True)
    t = np.arange(0.0, 1.5, 0.002)
    F = 2.0 + 40.0 * np.exp(-((t - 1.0) / 0.05) ** 2)
    hist = LoopTensions(t, F[:, None], ["C7"])
    free = tuning.tune(pr, law)
    unit = tuning.trajectory_stroke_peak(law, [1.0], hist)
    limit = 0.3 * free.params[0] * unit
    res = tuning.tune(pr, law, trajectory=hist, stroke_peak=limit)
    assert res.feasible and res.evaluation.stable_all
    assert tuning.trajectory_stroke_peak(law, res.params, hist) <= limit * (1 + 1e-12)
    assert res.params[0] == pytest.approx(limit / unit, rel=3e-4)
    loose = tuning.tune(pr, law, trajectory=hist, stroke_peak=10 * free.params[0] * unit)
    assert loose.params[0] == pytest.approx(free.params[0], rel=1e-4)   # Brent: 1e-5 in log10


def test_bad_trajectory_inputs_are_refused():
    pr = _problem()
    law = SingleIFF(pr, highpass=True)
    t = np.arange(0.0, 1.0, 0.01)
    with pytest.raises(TuningError, match="evenly spaced"):
        LoopTensions(np.r_[t[:50], t[51:]], np.ones((99, 1)), ["C7"])
    with pytest.raises(TuningError, match="tension table"):
        LoopTensions(t, np.ones((len(t), 2)), ["C7"])
    hist = LoopTensions(t, np.ones((len(t), 1)), ["C7"])
    with pytest.raises(TuningError, match="both"):
        tuning.tune(pr, law, trajectory=hist)
    with pytest.raises(TuningError, match="positive stroke"):
        tuning.tune(pr, law, trajectory=hist, stroke_peak=-1.0)
    with pytest.raises(TuningError, match="cables"):
        tuning.tune(pr, law, trajectory=LoopTensions(t, np.ones((len(t), 1)), ["C8"]), stroke_peak=1e-5)
