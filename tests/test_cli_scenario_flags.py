"""tensdrake simulate on a scenario: a flag given overrides the scenario's setting, a flag not given leaves
it, summary.json says which the flags set; the closed loop's time step is checked as the passive one's;
sampling and gains outside what a run covers are refused or said."""

import json
from pathlib import Path

import pytest

from tensdrake import catalog
from tensdrake.cli import build_parser, cmd_simulate, main
from tensdrake.diagrams.experiments.run import injection_cause
from tensdrake.diagrams.scenario import Scenario, ScenarioError, load_scenario
from tensdrake.diagrams.simulation import step_limit


def _resolved(*argv):
    args = build_parser().parse_args(["simulate", *argv, "--out", "unused"])
    return cmd_simulate._scenario(args)


@pytest.mark.parametrize("preset", ["thesis", "thesis-ctc", "thesis-ctc-unlimited"])
def test_a_preset_runs_as_written_its_own_settings_kept(preset):
    s, source, flags = _resolved("manipulator", "--preset", preset)
    p = load_scenario(preset)
    assert (s.duration, s.plant.time_step, s.log_period, s.bilateral, s.controller, s.loop.gains) == \
           (p.duration, p.plant.time_step, p.log_period, p.bilateral, p.controller, p.loop.gains)
    assert flags == {} and source == f"preset {preset}"


def test_every_flag_given_overrides_the_scenario():
    s, _, flags = _resolved("manipulator-prestressed", "--preset", "physical", "--duration", "0.2", "--log-period",
                            "0.004", "--time-step", "2e-5", "--controller", "ctc", "--disturbance", "pulse",
                            "--gain", "40", "--bilateral")
    assert (s.duration, s.log_period, s.plant.time_step, s.controller, s.disturbance, s.loop.gains, s.bilateral) == \
           (0.2, 0.004, 2e-5, "ctc", "pulse", [40.0], True)
    assert flags == {"duration": 0.2, "log_period": 0.004, "controller": "ctc", "disturbance": "pulse",
                     "loop.gains": [40.0], "bilateral": True, "plant.time_step": 2e-5}
    s, _, flags = _resolved("manipulator", "--preset", "thesis", "--no-bilateral")
    assert s.bilateral is False and flags == {"bilateral": False}


def test_a_station_run_takes_its_scenario_files_settings_and_says_what_the_flags_set(tmp_path, capsys):
    f = tmp_path / "short.yaml"
    f.write_text("structure: manipulator\nduration: 0.02\ncontroller: ctc+iff\nlog_period: 0.002\n")
    assert main(["simulate", "manipulator", "--scenario", str(f), "--no-progress", "--json",
                 "--out", str(tmp_path / "a")]) == 0
    d = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert (d["duration_s"], d["log_period_s"], d["samples"], d["set_by_flags"]) == (0.02, 0.002, 11, {})
    assert d["scenario_source"] == f"scenario file {f}" and d["time_step_s"] == 1e-4
    capsys.readouterr()
    assert main(["simulate", "manipulator", "--scenario", str(f), "--duration", "0.01", "--no-progress",
                 "--out", str(tmp_path / "b")]) == 0
    d = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert (d["duration_s"], d["log_period_s"], d["set_by_flags"]) == (0.01, 0.002, {"duration": 0.01})
    assert "with duration = 0.01 from the flags" in capsys.readouterr().out


def _one_line(capsys, argv, tmp_path):
    code = main([*argv, "--no-progress", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert not (tmp_path / "o").exists()
    return err[0]


def test_the_closed_loop_step_is_checked_like_the_passive_one(tmp_path, capsys):
    err = _one_line(capsys, ["simulate", "manipulator", "--preset", "thesis", "--time-step", "5e-4"], tmp_path)
    assert "--time-step 0.0005 s is above the explicit stability limit" in err and "--force" in err
    f = tmp_path / "coarse.yaml"
    f.write_text("structure: manipulator\ncontroller: ctc+iff\nplant:\n  time_step: 0.0005\n")
    err = _one_line(capsys, ["simulate", "manipulator", "--scenario", str(f)], tmp_path)
    assert f"the scenario file {f}'s plant.time_step 0.0005 s is above" in err


def test_sampling_the_run_cannot_fill_is_refused(tmp_path, capsys):
    err = _one_line(capsys, ["simulate", "manipulator", "--preset", "thesis", "--log-period", "2"], tmp_path)
    assert "--log-period 2 s is longer than the run (1.5 s)" in err
    err = _one_line(capsys, ["simulate", "planar", "--duration", "0.1", "--log-period", "0.5"], tmp_path)
    assert "--log-period 0.5 s is longer than the run (0.1 s)" in err


def test_a_passive_run_without_duration_says_where_one_comes_from(tmp_path, capsys):
    err = _one_line(capsys, ["simulate", "planar"], tmp_path)
    assert err.startswith("tensdrake simulate: error: --duration: a passive run has no scenario")


def test_a_gain_that_injects_energy_is_said(tmp_path, capsys):
    assert main(["simulate", "manipulator", "--preset", "thesis-ctc", "--gain", "1e12", "--duration", "0.02",
                 "--no-progress", "--out", str(tmp_path / "g")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    d = json.loads((tmp_path / "g" / "summary.json").read_text())
    assert d["iff_energy_J"] < 0
    assert any("the IFF loop injected" in w and "gain 1e+12" in w for w in d["warnings"])
    assert any("strokes reached their limit" in w for w in d["warnings"])
    assert err == [f"tensdrake simulate: warning: {w}" for w in d["warnings"]]


def test_a_structure_without_a_scenario_keeps_its_own_cables_and_stable_step(tmp_path, capsys):
    """No preset named: the structure's tension-only cables and its passive run's automatic step, not the
    thesis preset's bilateral cables at 1e-4 s (a tension-only structure's cables would push)."""

    plated = str(Path(__file__).parent / "data" / "prism4_plated.yaml")
    s, source, flags = _resolved(plated, "--disturbance", "noise-top", "--duration", "0.05")
    assert s.bilateral is False and source.startswith("structure's own scenario")
    assert s.plant.time_step == step_limit(catalog.load(plated)).stable
    assert main(["simulate", plated, "--disturbance", "noise-top", "--duration", "0.05", "--no-progress",
                 "--out", str(tmp_path / "o")]) == 0
    d = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert d["bilateral"] is False and d["min_tension_N"] >= 0.0 and d["time_step_s"] == s.plant.time_step
    # a preset's settings when it is named
    s, _, _ = _resolved("manipulator", "--preset", "thesis", "--disturbance", "pulse")
    assert s.bilateral is True and s.plant.time_step == 1e-4


def test_with_changes_nested_settings_by_name_and_names_a_wrong_one():
    p = load_scenario("thesis")
    s = p.with_(duration=0.6, loop={"gains": [120]}, ctc={"kp": 500}, plant={"time_step": 5e-5})
    assert (s.duration, s.loop.gains, s.ctc.kp, s.plant.time_step) == (0.6, [120.0], 500.0, 5e-5)
    # what was not named keeps its value, and the original is untouched
    assert s.loop.cables == p.loop.cables and s.ctc.cables == p.ctc.cables and s.sensor.highpass_hz == 5.0
    assert p.loop.gains == [70.0] and p.duration == 1.5
    for change, says in (({"loop": {"gainz": [1]}}, "'loop.gainz' is no setting (the keys of loop are gains,"),
                         ({"loop": {"gains": "seventy"}}, "loop.gains must be a list such as [70.0], got 'seventy'"),
                         ({"durations": 1}, "'durations' is no setting"),
                         ({"ctc": 3}, "ctc must be a mapping of its settings")):
        with pytest.raises(ScenarioError) as e:
            p.with_(**change)
        assert says in str(e.value) and "\n" not in str(e.value)


def test_set_on_the_command_line_is_the_same_change():
    s, _, flags = _resolved("manipulator", "--preset", "thesis", "--set", "loop.gains=[120]", "--set", "ctc.kp=500",
                            "--set", "sensor={highpass_hz: 2}", "--duration", "0.2")
    assert (s.loop.gains, s.ctc.kp, s.sensor.highpass_hz, s.sensor.highpass_zeta, s.duration) == ([120.0], 500.0, 2.0,
                                                                                                   1.0, 0.2)
    assert flags == {"loop.gains": [120], "ctc.kp": 500, "sensor.highpass_hz": 2, "duration": 0.2}


@pytest.mark.parametrize("extra, says", [
    (["--set", "loop.gainz=[1]"], "--set: 'loop.gainz' is no setting"),
    (["--set", "loop.gains=seventy"], "--set: loop.gains must be a list such as [70.0], got 'seventy'"),
    (["--set", "loop.gains"], "write KEY=VALUE"),
    (["--set", "loop.gains=[1,"], "is not a YAML value"),
    (["--set", "duration=0.3", "--duration", "0.2"], "duration is given twice"),
])
def test_a_wrong_set_is_one_line(tmp_path, capsys, extra, says):
    err = _one_line(capsys, ["simulate", "manipulator", "--preset", "thesis", *extra], tmp_path)
    assert says in err


@pytest.mark.parametrize("argv", [["trajectory", "manipulator", "--time", "1.0"], ["modes", "manipulator", "--time", "1.0"],
                                  ["plant", "manipulator", "--times", "1.0"], ["tune", "manipulator"]],
                         ids=lambda a: a[0])
def test_a_scenario_of_another_structure_is_refused_everywhere(tmp_path, capsys, argv):
    """Its motion, loop cables and bodies are that structure's: refused as simulate refuses it, not run
    along the chapter-8 motion of STRUCTURE."""
    f = tmp_path / "other.yaml"
    f.write_text("structure: manipulator-prestressed\nduration: 0.5\n")
    assert main([*argv, "--scenario", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "runs structure 'manipulator-prestressed', not 'manipulator'" in err[0], err


def test_a_run_that_ends_before_the_motion_says_so_and_claims_no_motion(tmp_path, capsys):
    assert main(["simulate", "manipulator", "--preset", "thesis", "--duration", "0.3", "--no-progress",
                 "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    d = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert any(w.startswith("the run ends at 0.3 s, before the motion starts (0.5 s)") for w in d["warnings"])
    assert "while the CTC moved" not in err
    # a loop's energy balance at rest is not blamed on a motion the run never had
    assert "settling from the start state" in injection_cause(Scenario(controller="ctc+iff", duration=0.3))
    assert "while the CTC moved" in injection_cause(Scenario(controller="ctc+iff", duration=0.6))
