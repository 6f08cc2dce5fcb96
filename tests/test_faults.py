"""Faults: a snapped cable carries exactly zero from its time on (both cable kernels and the AutoDiff
path agree), a failed sensor reads stuck/zero/noisy, a dead piezo freezes, a saturated one sits at its
limit; the run goes on; bad settings are named. Short runs (0.08 s) of the thesis-ctc preset."""

from dataclasses import replace

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff

from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import Scenario, ScenarioError, load_scenario, save_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.systems.actuators.piezo import HALF_RANGE
from tensdrake.systems.faults import CableSnap, Faults, PiezoFault, SensorFault
from test_cables import slider

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

T_FAULT, DURATION = 0.04, 0.08


def thesis(gain=70.0, **faults):
    s = load_scenario("thesis-ctc")
    return replace(s, duration=DURATION, loop=replace(s.loop, gains=[gain]), faults=Faults(**faults))


@pytest.fixture(scope="module")
def healthy_gain0():
    return run(build_station(thesis(0.0)), progress=False)


def after(r):
    return r.t >= T_FAULT - 1e-12


def test_a_snapped_cable_carries_zero_from_its_time_on():
    r = run(build_station(thesis(cable_snaps=[CableSnap(cable=3, time=T_FAULT)])), progress=False)
    assert r.summary["complete"] and r.t[-1] == pytest.approx(DURATION)      # the run goes on
    f = r.series["tensions"][:, 2]
    assert np.all(f[after(r)] == 0.0) and np.all(np.abs(f[~after(r)]) > 1.0)
    assert np.all(np.abs(r.series["tensions"][after(r)][:, [0, 1, 3]]) > 1.0)
    assert any("cable 3 snaps at 0.04 s" in n for n in r.summary["notes"])


def test_intact_input_scales_the_cable_in_both_kernels_and_autodiff():
    out = {}
    for fast in (True, False):
        diagram, plant, cables, _ = slider("force", fast=fast)
        ctx = diagram.CreateDefaultContext()
        plant.SetPositions(plant.GetMyMutableContextFromRoot(ctx), [-1.02])
        plant.SetVelocities(plant.GetMyMutableContextFromRoot(ctx), [0.3])
        cc = cables.GetMyMutableContextFromRoot(ctx)
        values = []
        for e in (1.0, 0.5, 0.0):
            cables.GetInputPort("intact").FixValue(cc, [e])
            values.append(cables.GetOutputPort("tensions").Eval(cc)[0])
        out[fast] = values
        # AutoDiff (the linearisation's path) agrees, and the snapped cable has zero derivative too
        ad = cables.ToAutoDiffXd()
        actx = ad.CreateDefaultContext()
        x = InitializeAutoDiff(np.array([-1.02, 0.3]))[:, 0]
        ad.GetInputPort("plant_state").FixValue(actx, x)
        ad.GetInputPort("intact").FixValue(actx, np.array([AutoDiffXd(0.0)]))
        f = ad.GetOutputPort("tensions").Eval(actx)[0]
        assert f.value() == 0.0 and np.all(f.derivatives() == 0.0)
        ad.GetInputPort("intact").FixValue(actx, np.array([AutoDiffXd(0.5)]))
        assert ad.GetOutputPort("tensions").Eval(actx)[0].value() == pytest.approx(values[1], rel=1e-13)
    assert out[True][2] == 0.0 and out[True][1] == pytest.approx(0.5 * out[True][0], rel=1e-12)
    assert out[True] == pytest.approx(out[False], rel=1e-13)


def test_sensor_stuck_zero_noisy(healthy_gain0):
    # gain 0: the law's reading does not act back, so every difference to the healthy run is the fault's
    h = healthy_gain0.series["sensed_tensions"]
    faults = [SensorFault(cable=7, time=T_FAULT, mode="stuck"), SensorFault(cable=8, time=T_FAULT, mode="zero"),
              SensorFault(cable=9, time=T_FAULT, mode="noisy", noise_rms_N=2.0, noise_period=1e-3)]
    r = run(build_station(thesis(0.0, sensors=faults)), progress=False)
    y, a = r.series["sensed_tensions"], after(r)
    assert np.array_equal(y[~a], h[~a])                            # bit-identical before the fault
    assert np.ptp(y[a, 0]) == 0.0 and np.ptp(h[a, 0]) > 1e-3       # stuck: held ...
    assert abs(y[a, 0][0] - h[a, 0][0]) < 0.02 * np.ptp(h[:, 0])   # ... at its reading one step before
    assert np.all(y[a, 1] == 0.0)                                  # zero
    noise = y[a, 2] - h[a, 2]
    assert np.std(noise) == pytest.approx(2.0, rel=0.35) and abs(np.mean(noise)) < 1.0      # 41 samples
    assert np.array_equal(y[:, 3:], h[:, 3:])                      # the healthy sensors untouched
    again = run(build_station(thesis(0.0, sensors=faults)), progress=False)
    assert np.array_equal(again.series["sensed_tensions"], y)      # the noise is the seed's


def test_a_dead_piezo_freezes_and_a_saturated_one_sits_at_its_limit():
    faults = [PiezoFault(cable=7, time=T_FAULT, mode="dead"),
              PiezoFault(cable=10, time=T_FAULT, mode="saturated", limit="lower")]
    r = run(build_station(thesis(70.0, piezos=faults)), progress=False)
    d, a = r.series["strokes"], after(r)
    assert r.summary["complete"]
    assert np.ptp(d[a, 0]) == 0.0 and np.ptp(d[~a, 0]) > 0.0 and np.ptp(d[a, 1]) > 0.0
    assert np.all(d[a, 3] == -HALF_RANGE)              # the preset's stroke limit: the APA's
    # after the rate filter's 2 ms tail the rate is zero but for the sampled filter's round-off at rest
    # (C x + D u of a state at its fixed point: measured 2.8e-17 m/s, rates here are ~1e-3 m/s)
    assert np.all(np.abs(r.series["stroke_rates"][a][3:, 0]) <= 1e-15)


def test_faults_round_trip_through_the_scenario_file(tmp_path):
    s = thesis(cable_snaps=[CableSnap(5, 0.2)], sensors=[SensorFault(8, 0.1, "noisy", 0.5, 2e-4)],
               piezos=[PiezoFault(12, 0.3, "saturated", "lower")])
    save_scenario(s, tmp_path / "s.yaml")
    assert load_scenario(str(tmp_path / "s.yaml")).faults == s.faults


@pytest.mark.parametrize("faults, what", [
    (dict(cable_snaps=[CableSnap(19, 0.1)]), "cable 19 must be an integer 1..18"),
    (dict(cable_snaps=[CableSnap(3, -0.1)]), "must be finite and >= 0"),
    (dict(cable_snaps=[CableSnap(3, 0.1), CableSnap(3, 0.2)]), "snaps twice"),
    (dict(sensors=[SensorFault(3, 0.1)]), "cable 3 has no sensor"),
    (dict(sensors=[SensorFault(7, 0.1, "broken")]), "mode 'broken'"),
    (dict(sensors=[SensorFault(7, 0.1, "noisy", noise_rms_N=0.0)]), "noise_rms_N"),
    (dict(piezos=[PiezoFault(7, 0.1, "saturated", "sideways")]), "limit 'sideways'"),
])
def test_bad_fault_settings_are_named(faults, what):
    with pytest.raises(ScenarioError, match=what):
        build_station(thesis(**faults))


def test_sensor_faults_need_a_loop():
    with pytest.raises(ScenarioError, match="no loop law"):
        build_station(Scenario(controller="ctc", duration=0.01, faults=Faults(sensors=[SensorFault(7, 0.0)])))
