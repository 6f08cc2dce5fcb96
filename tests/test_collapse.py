"""The feedback set-up's collapse (preset thesis-ctc-unlimited) and the synthesised gain that holds, in the nonlinear run (README,
"Why the feedback set-up collapsed"). Runs to t = 1.1 s, just past the fold at the cycle's peak where the
thesis's model leaves the trajectory (the long check: benchmarks/bench_collapse.py)."""

from dataclasses import replace

import control
import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.control import tuning
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.tuning_study import reference_loop_tensions

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def _max_error_mm(gain: float) -> float:
    s = load_scenario("thesis-ctc-unlimited")
    s = replace(s, duration=1.1, loop=replace(s.loop, gains=[gain]))
    return 1e3 * run(build_station(s), progress=False).summary["max_tracking_error_m"]


def test_the_gain_whose_strokes_fit_the_piezo_holds_where_the_thesis_gain_collapses():
    """The largest single IFF gain (with the 5 Hz high-pass) whose strokes in answer to the mid cables'
    tensions along the reference stay within the piezo's +-60 um (tuning.trajectory_strokes; linear in
    the gain, so limit / stroke at g = 1; 10 ms samples here: 33 m/s, 31.8 at the CLI's 4 ms) keeps the
    nonlinear run of the thesis's model within 6 mm up to t = 1.1 s (the CTC alone: 2.9 mm); the thesis's
    g = 70 (strokes 133 um along the reference) has left the trajectory by then (21 mm at 1.1 s, 62 mm
    later; the measured collapse boundary lies between 50 and 70 m/s)."""
    m = catalog.load("manipulator")
    cables = [c.name for c in m.cables[6:12]]
    hist = reference_loop_tensions(m, cables, step=0.01)
    problem = tuning.Problem.from_statespaces([_dummy_plant(cables)], [0.0], m.cables[6].specific_stiffness, 1e6)
    law = tuning.SingleIFF(problem, highpass=True)
    g = 60e-6 / tuning.trajectory_stroke_peak(law, [1.0], hist)
    assert 28.0 < g < 36.0
    assert tuning.trajectory_stroke_peak(law, [70.0], hist) > 2 * 60e-6
    assert _max_error_mm(g) < 6.0
    assert _max_error_mm(70.0) > 15.0


def _dummy_plant(cables):
    """A plant with the loop's signal names (the trajectory stroke depends on the law alone)."""
    n = len(cables)
    return control.ss(-np.eye(1), np.ones((1, 1 + n)), np.ones((1 + n, 1)), np.zeros((1 + n, 1 + n)),
                      inputs=["w_1"] + [f"u_{c}" for c in cables], outputs=["z_1"] + [f"y_{c}" for c in cables])
