"""The Table 20 metric (eqs. 8.4, 8.5) on synthetic signals of known power, and the experiment's command line."""

import json

import numpy as np
import pytest

from tensdrake.cli import main
from tensdrake.diagrams.experiments import attenuation as at
from tensdrake.diagrams.scenario import scenario_model

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def test_average_power_of_a_sine_and_of_white_noise():
    """A sin(w t) over whole periods has power A^2/2 (trapezoid on 20001 samples: 1e-8); white noise of
    variance s^2 has power s^2 within 4 standard errors (2 s^2 sqrt(2/N) for N samples)."""
    t = np.linspace(0.0, 2.0, 20001)
    x = np.column_stack([3.0 * np.sin(2 * np.pi * 5 * t), 0.5 * np.cos(2 * np.pi * 7 * t)])
    assert at.average_power(x, t) == pytest.approx([4.5, 0.125], rel=1e-8)
    rng = np.random.default_rng(1)
    n = 200_000
    w = 2.0 * rng.standard_normal(n)
    tn = np.arange(n) * 1e-4
    assert at.average_power(w, tn)[0] == pytest.approx(4.0, abs=4 * 4.0 * np.sqrt(2 / n))


def test_the_window_counts_only_what_follows_it():
    """The pulse metric starts at the falling edge: what happens before does not count."""
    t = np.linspace(0.0, 1.0, 10001)
    x = np.where(t < 0.5, 100.0, np.sin(2 * np.pi * 10 * (t - 0.5)))
    assert at.average_power(x, t, t_from=0.5)[0] == pytest.approx(0.5, rel=1e-6)
    with pytest.raises(at.ExperimentError, match="fewer than two samples"):
        at.average_power(x, t, t_from=2.0)


def test_relative_attenuation_of_known_deviations():
    """Deviations (8.4) from each loop's own undisturbed run: open 2 sin, closed 1 sin, whatever the
    undisturbed motions are, give (4 - 1) / 4 = 75 % (eq. 8.5); a closed loop twice as large, -300 %."""
    t = np.linspace(0.0, 1.0, 5001)
    s = np.sin(2 * np.pi * 8 * t)[:, None] * np.ones(3)
    base_o = {w: np.outer(t, [1.0, 2.0, 3.0]) for w in at.SIGNALS}
    base_c = {w: np.cos(t)[:, None] * np.ones(3) for w in at.SIGNALS}
    open_run = {w: base_o[w] + 2 * s for w in at.SIGNALS}
    closed_run = {w: base_c[w] + s for w in at.SIGNALS}
    table = at.table20(open_run, closed_run, base_o, base_c, t, 0.0)
    assert all(table[a][w] == pytest.approx(75.0, rel=1e-9) for a in at.AXES for w in at.SIGNALS)
    worse = at.relative_power_attenuation(s, 2 * s, t)
    assert worse == pytest.approx([-300.0] * 3)


def test_task_signals_from_station_series():
    pose = np.arange(12.0).reshape(2, 6)        # roll pitch yaw x y z
    vel = 10 + np.arange(12.0).reshape(2, 6)    # w (3), v (3)
    s = at.task_signals({"platform_pose": pose, "platform_velocity": vel})
    assert s["u"].tolist() == [[3, 4, 5], [9, 10, 11]] and s["phi"].tolist() == [[0, 1, 2], [6, 7, 8]]
    assert s["u_dot"][0].tolist() == [13, 14, 15] and s["phi_dot"][0].tolist() == [10, 11, 12]


def test_cases_and_bad_settings():
    c = at.cases("noise", "thesis", 70.0, 3)
    assert len(c) == 8 and [x.controller for x in c[:2]] == ["ctc", "ctc+iff"] and c[-1].seed == 2
    assert len(at.cases("pulse", "physical", None, 5)) == 4          # the pulse is deterministic: one seed
    for args, text in ((("wind", "thesis", None, 1), "disturbance"), (("noise", "x", None, 1), "preset"),
                       (("noise", "thesis", None, 0), "seeds"), (("noise", "thesis", -1.0, 1), "gain")):
        with pytest.raises(at.ExperimentError, match=text):
            at.cases(*args)


def test_seeds_change_the_noise_and_only_the_noise():
    a = at.scenario_of(at.Case("thesis", "ctc+iff", "noise", 0, 70.0, 0.2))
    b = at.scenario_of(at.Case("thesis", "ctc+iff", "noise", 1, 70.0, 0.2))
    assert a.top_wrench.noise.seed + 1 == b.top_wrench.noise.seed
    assert a.base_motion.noise.seed + 1 == b.base_motion.noise.seed
    assert a.loop.gains == [70.0] and a.duration == 0.2 and a.controller == "ctc+iff"


@pytest.mark.parametrize("args, text", [
    (["--seeds", "0"], "seeds must be a positive integer"),
    (["--gain", "-3"], "IFF gain (m/s) must be >= 0"),
    (["--duration", "0"], "duration (s) must be positive"),
    (["--workers", "0"], "worker processes must be a positive integer"),
    (["--preset", "nope"], "preset"),
])
def test_experiment_bad_input(capsys, tmp_path, args, text):
    code = main(["experiment", "attenuation", "--disturbance", "noise", "--out", str(tmp_path / "o")] + args)
    err = capsys.readouterr().err
    assert code == 2 and text in err and "Traceback" not in err


def test_seeds_leave_the_sensor_noise_alone():
    """The physical preset's sensor noise follows the scenario seed: the same in every run, so the
    deviation from the undisturbed run is the disturbance's alone."""
    runs = [at.scenario_of(c) for c in at.cases("noise", "physical", None, 3, 0.2, window="onset")]
    assert {s.seed for s in runs} == {runs[0].seed}
    assert len({s.top_wrench.noise.seed for s in runs[2:]}) == 3


def test_a_window_must_fit_in_the_run():
    with pytest.raises(at.ExperimentError, match="falling edge"):
        at.cases("pulse", "thesis", None, 1, 0.7)
    assert at.window_start(at.cases("pulse", "thesis", None, 1, 0.8)[2]) == pytest.approx(0.5 + 0.2365)
    with pytest.raises(at.ExperimentError, match="onset"):
        at.cases("noise", "thesis", None, 1, 0.1, window="onset")
    with pytest.raises(at.ExperimentError, match="the motion"):
        at.cases("noise", "thesis", None, 1, 0.4)
    assert at.cases("pulse", "thesis", None, 1)[2].pulse_direction == "all-six"     # the author's reading
    assert at.cases("pulse", "physical", None, 1)[2].pulse_direction == "x"


def test_left_reference_at_is_the_first_sample_beyond_the_limit():
    t = np.linspace(0, 1, 11)
    q_ref = np.zeros((11, 8))
    q = q_ref.copy()
    q[:, 2 + 4] = np.where(t >= 0.7, 0.03, 0.01)          # y of the joint starting at column 2
    assert at.left_reference_at(t, q, q_ref, 2) == pytest.approx(0.7)
    assert at.left_reference_at(t, q, q_ref, 2, limit=0.05) is None


def test_results_are_written_complete_or_not_at_all(tmp_path, monkeypatch):
    """A failure while writing (here: the plots) leaves neither the folder nor a staging folder."""
    t = np.linspace(0.0, 0.3, 31)
    sig = {w: np.zeros((31, 3)) for w in at.SIGNALS}
    run = {"case": at.Case("thesis", "ctc", "none"), "t": t, "signals": sig, "loop_tensions": np.zeros((31, 6)),
           "loop_cables": [7, 8, 9, 10, 11, 12], "power": None, "summary": {}, "scenario_yaml": "x: 1\n"}
    result = {"disturbance": "noise", "preset": "thesis", "window_from_s": 0.1, "runs": [run] * 4}

    def broken(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(at, "plots", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        at.write(result, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    s = at.write(result, tmp_path / "out", plots_too=False)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["attenuation.json", "scenarios", "timeseries.npz"]
    assert s["scenarios"][0] == "scenarios/00_ctc_none_seed0.yaml" and list(tmp_path.iterdir()) == [tmp_path / "out"]


def test_runs_the_monitor_stopped_are_measured_over_the_samples_all_share():
    t = np.arange(10) * 0.1
    assert at._common_samples([t, t[:7], t]) == 7
    stopped = np.append(t[:7], 0.63)             # the runner's sample at the stopping time, off the grid
    assert at._common_samples([t, stopped]) == 7
    with pytest.raises(at.ExperimentError, match="different times"):
        at._common_samples([t, t + 0.05])


def test_loop_cables_move_the_piezo_stacks_in_every_run():
    """--loop-cables: the IFF loops and the piezo stacks on a placement (DEGC's, README), the same
    structure in the open and the closed loop; a bad list is one message before any run."""
    degc = [3, 4, 6, 9, 16, 18]
    runs = [at.scenario_of(c) for c in at.cases("pulse", "physical", None, 1, None, loop_cables=degc)]
    assert all(s.piezo_cables == degc and s.loop.cables == degc for s in runs)
    model = scenario_model(runs[0])
    assert [k + 1 for k, c in enumerate(model.cables) if c.actuation == "piezo"] == degc
    with pytest.raises(at.ExperimentError, match=r"loop cables \[3, 99\].*1\.\.23"):
        at.cases("pulse", "physical", None, 1, None, loop_cables=[3, 99])
    # the thesis model (no prestress) moves its stacks too: its home tensions come from inverse statics
    thesis = [at.scenario_of(c) for c in at.cases("pulse", "thesis", None, 1, None, loop_cables=[3, 4])]
    model = scenario_model(thesis[0])
    assert [k + 1 for k, c in enumerate(model.cables) if c.actuation == "piezo"] == [3, 4]


@pytest.mark.parametrize("args, text", [
    (["--preset", "physical", "--loop-cables", "3,99"], "--loop-cables: '99' is no cable"),
    (["--preset", "physical", "--loop-cables", "3,C3"], "listed twice"),
    (["--preset", "both", "--loop-cables", "3,4"], "name one preset"),
])
def test_loop_cables_bad_input(capsys, tmp_path, args, text):
    code = main(["experiment", "attenuation", "--disturbance", "pulse", "--out", str(tmp_path / "o")] + args)
    err = capsys.readouterr().err
    assert code == 2 and text in err and not (tmp_path / "o").exists()


def _synthetic_runs(monkeypatch, energy_sign=-1.0):
    """run_sweep replaced by runs of known deviations: the closed loop doubles x, halves y and z."""

    def fake(fn, todo, **kw):
        t = np.linspace(0.0, 1.5, 301)
        out = []
        for case in todo:
            wave = np.sin(40 * t)[:, None] * np.ones(3) * (case.disturbance != "none")
            scale = np.array([2.0, 0.5, 0.5]) if case.controller == "ctc+iff" else np.ones(3)
            sig = {w: wave * scale for w in at.SIGNALS}
            closed = case.controller == "ctc+iff"
            out.append({"case": case, "t": t, "signals": sig, "loop_tensions": np.zeros((301, 6)),
                        "loop_cables": [7, 8, 9, 10, 11, 12],
                        "power": energy_sign * np.ones((301, 6)) if closed else None,
                        "summary": {"stopped": None, "left_reference_at_s": None, "max_tracking_error_m": 1e-3,
                                    "slack_cables": [3] if closed else [], "stroke_saturations": 5 if closed else 0,
                                    "min_tension_N": 0.0},
                        "scenario_yaml": "x: 1\n", "gains": [70.0]})
        return out
    monkeypatch.setattr(at, "run_sweep", fake)             # the name the experiment calls


def test_results_that_contradict_the_experiment_are_flagged(monkeypatch):
    _synthetic_runs(monkeypatch)
    r = at.experiment("pulse", "physical", seeds=1, progress=False)
    assert r["attenuation_percent"]["x"]["u"] == pytest.approx(-300.0) and r["iff_energy_J"][0] < 0
    w = r["warnings"]
    assert any(x.startswith("negative attenuation") and "x u (-300.0 %)" in x and " y " not in x for x in w)
    assert any("put energy into the structure" in x for x in w)
    assert any("cables 3 went slack" in x for x in w) and any("strokes saturated" in x for x in w)
    assert r["thesis_percent"] is None
    assert "no thesis column to compare with: physical runs manipulator-prestressed, and Table 20 is of manipulator" in w
    assert at.no_thesis_column("thesis", [1, 2], "pulse") == "the loop is on cables 1, 2, and Table 20's is on 7, 8, 9, 10, 11, 12"
    assert at.no_thesis_column("thesis", None, "scenario").startswith("the scenario's own disturbance is none of Table 20's")
    # the thesis's own set-up keeps its column, and a dissipating loop is not flagged
    _synthetic_runs(monkeypatch, energy_sign=1.0)
    r = at.experiment("pulse", "thesis", seeds=1, progress=False)
    assert r["thesis_percent"] == at.THESIS_TABLE20["pulse"]
    assert not any("energy" in x or "thesis" in x for x in r["warnings"])


def test_the_command_line_says_the_warnings_and_prints_no_thesis_column(monkeypatch, tmp_path, capsys):
    _synthetic_runs(monkeypatch)
    out = tmp_path / "o"
    assert main(["experiment", "attenuation", "--preset", "physical", "--disturbance", "pulse", "--out", str(out)]) == 0
    text, err = capsys.readouterr()
    d = json.loads((out / "attenuation.json").read_text())
    assert err.strip().splitlines() == [f"tensdrake experiment attenuation: warning: {x}" for x in d["warnings"]]
    assert "-300.0" in text and "(" not in text.split("du/dt")[1].split("IFF energy")[0]     # no thesis column
    assert "+-" not in text                                                                  # one seed, no spread
    assert "stroke saturations 5 logged samples" in text and "[" not in text                 # no Python list
    z = np.load(out / "timeseries.npz")
    assert list(z["02_ctc_pulse_seed0.u.names"]) == ["x", "y", "z"] and str(z["02_ctc_pulse_seed0.u.unit"]) == "m"
    assert str(z["03_ctc_iff_pulse_seed0.power.unit"]) == "W"


def test_the_command_line_reads_phi_as_the_authors_yaw_pitch_roll_beside_the_thesis(monkeypatch, tmp_path, capsys):
    _synthetic_runs(monkeypatch, energy_sign=1.0)
    assert main(["experiment", "attenuation", "--preset", "thesis", "--disturbance", "pulse", "--no-progress",
                 "--out", str(tmp_path / "o")]) == 0
    text = capsys.readouterr().out
    d = json.loads((tmp_path / "o" / "attenuation.json").read_text())
    yaw_first = d["phi_as_yaw_pitch_roll"]["shared"]
    assert (f"dphi with the rows as the author's [yaw, pitch, roll]: x {yaw_first['x']:.1f} "
            f"({at.THESIS_TABLE20['pulse']['x']['phi']:.1f}), y") in text
