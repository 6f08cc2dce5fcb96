"""Loss of equilibrium: each cause stops the run at the check that sees it, names time and cause, keeps
the partial results marked incomplete; the thesis's H-inf gain is the test case (short runs)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from tensdrake.cli import main
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import Scenario, ScenarioError
from tensdrake.diagrams.station import build_station
from tensdrake.systems.monitor import SCREEN, SCREEN_DEG, MonitorConfig, _rotation_deg, _rotation_deg_fast


def test_the_thesis_hinf_gain_is_stopped_and_named(tmp_path, capsys):
    # g = 25.58e3 (Table 17's H-inf optimum, which the thesis reports collapsing the structure), in the
    # thesis's model (strokes unlimited: with the piezo's +-60 um of preset thesis-ctc it is not stopped in 0.05 s)
    argv = ["simulate", "manipulator", "--preset", "thesis-ctc-unlimited", "--gain", "25580", "--duration", "0.05",
            "--no-progress", "--json", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 1
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["complete"] is False
    stop = summary["stopped"]
    assert stop["cause"] in ("energy", "non_finite") and 0 < stop["time_s"] < 0.05
    line = err.strip().splitlines()
    assert len(line) == 1 and "loss of equilibrium at t = " in line[0] and stop["cause"] in line[0]
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["complete"] is False and on_disk["stopped"] == stop
    data = np.load(tmp_path / "timeseries.npz")
    assert 1 <= len(data["t"]) and data["t"][-1] <= stop["time_s"] + 1e-12     # the partial series kept
    assert np.all(np.isfinite(data["q"]))


def test_the_pose_check_names_the_distance():
    # the CTC tracks to 1e-16 m from rest: start the top platform moving along x at 0.2 m/s
    st = build_station(Scenario(controller="ctc", duration=0.05))
    names = st.model_plant.kinematics.q_names
    start = names.index(f"{st.model.joint_of(st.top_platform).name}.roll")
    v0 = np.zeros(len(names))
    v0[start + 3] = 0.2
    s = replace(st.scenario, initial_v=list(v0), monitor=MonitorConfig(max_pose_error_m=1e-4, energy_growth=0.0))
    r = run(build_station(s), progress=False)
    stop = r.summary["stopped"]
    assert r.summary["complete"] is False and stop["cause"] == "pose"
    assert stop["value"] > 1e-4 == stop["limit"] and "from the reference" in stop["diagnostic"]
    assert 0 < stop["time_s"] < 0.05 and r.summary["sim_time_s"] == pytest.approx(stop["time_s"])
    # the last logged sample is the stopping state: its distance is what the monitor measured
    ref, pose = r.series["q_reference"][-1], r.series["platform_pose"][-1]
    assert r.t[-1] == pytest.approx(stop["time_s"])
    assert np.linalg.norm(pose[3:] - ref[start + 3:start + 6]) == pytest.approx(stop["value"], rel=1e-9)
    # one check earlier it was still within the limit
    ref, pose = r.series["q_reference"][-2], r.series["platform_pose"][-2]
    assert np.linalg.norm(pose[3:] - ref[start + 3:start + 6]) <= 1e-4


def test_the_energy_check_fires_on_motion_the_reference_cannot_explain():
    s = Scenario(duration=0.02, initial_v=[0.0] * 17 + [1.0], monitor=MonitorConfig(energy_floor_J=1e-4))
    r = run(build_station(s), progress=False)
    stop = r.summary["stopped"]
    assert stop["cause"] == "energy" and stop["time_s"] == 0.0 and stop["value"] > stop["limit"] == pytest.approx(1e-3)


def test_a_slack_tension_only_cable_is_named():
    base = Scenario(structure="manipulator-prestressed", bilateral=False, duration=0.02)
    rl = build_station(base).rest_lengths.copy()
    rl[2] += 0.01                           # cable 3 one centimetre too long: slack at once
    r = run(build_station(replace(base, rest_lengths=list(rl))), progress=False)
    stop = r.summary["stopped"]
    assert stop["cause"] == "slack" and stop["time_s"] == 0.0 and stop["value"] == pytest.approx(0.01, abs=1e-3)
    name = build_station(base).model.cables[2].name
    assert f"cable {name} is slack" in stop["diagnostic"]


def test_off_or_healthy_runs_are_complete():
    for on in (False, True):
        r = run(build_station(Scenario(duration=0.01, monitor=MonitorConfig(enabled=on))), progress=False)
        assert r.summary["complete"] is True and r.summary["stopped"] is None
        assert r.summary["monitor_checks"] == (11 if on else 0)       # t = 0, 1 ms, ..., 10 ms


@pytest.mark.parametrize("change, what", [(dict(max_slack_m=-1.0), "max_slack_m"),
                                          (dict(check_period=float("nan")), "check_period"),
                                          (dict(enabled="yes"), "enabled")])
def test_bad_monitor_settings_are_named(change, what):
    with pytest.raises(ScenarioError, match=what):
        build_station(Scenario(duration=0.01, monitor=MonitorConfig(**change)))


def test_the_fast_rotation_angle_is_the_exact_one_within_round_off():
    # every check computes the scalar form; the exact numpy form decides within the screen's margin
    rng = np.random.default_rng(3)
    a = rng.uniform(-np.pi, np.pi, (500, 3))
    b = np.vstack([rng.uniform(-np.pi, np.pi, (250, 3)), a[250:] + rng.normal(0, 1e-7, (250, 3))])  # near-equal too
    err = max(abs(_rotation_deg_fast(x, y) - _rotation_deg(x, y)) for x, y in zip(a, b))
    # arccos near 1 turns the 1e-16 round-off of the trace into ~1e-6 deg: far inside the screen's margin
    assert err < 1e-5 and 1e-5 < (1 - SCREEN) * 1.0 + SCREEN_DEG


@pytest.mark.parametrize("excess", [-1e-9, 1e-9])
def test_the_screened_pose_check_decides_as_the_exact_one_at_its_limit(excess):
    # the platform turned about x by the limit +- 1e-9 deg at t = 0 (the reference at home): stopped
    # exactly when the exact angle exceeds the limit
    st = build_station(Scenario(controller="ctc", duration=0.001))
    names = st.model_plant.kinematics.q_names
    roll = names.index(f"{st.model.joint_of(st.top_platform).name}.roll")
    q0 = st.model_plant.kinematics.q0.copy()
    limit = 0.5
    q0[roll] += np.radians(limit + excess)
    s = replace(st.scenario, initial_q=list(q0), monitor=MonitorConfig(max_pose_error_deg=limit, max_pose_error_m=0.0,
                                                                       energy_growth=0.0))
    r = run(build_station(s), progress=False)
    stop = r.summary["stopped"]
    if excess > 0:
        assert stop["cause"] == "pose" and stop["time_s"] == 0.0 and stop["value"] > limit
    else:
        assert stop is None or stop["time_s"] > 0.0
