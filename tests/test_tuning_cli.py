"""`tensdrake tune`: the JSON a user reads (issue keys), the plant file round trip, bad input."""

import json

import numpy as np
import pytest

from tensdrake.cli import main
from tensdrake.diagrams.scenario import load_scenario

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


@pytest.fixture(scope="module")
def plant_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("tune") / "pa2.npz"
    assert main(["plant", "manipulator", "--plant", "pa2", "--times", "0.5,1.0", "--out", str(path)]) == 0
    return str(path)


def _tune(capsys, *args):
    code = main(["tune", "manipulator", "--json", *args])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if out.out.strip() else None), out.err


def test_tune_json_has_the_issue_keys(capsys, plant_file, tmp_path):
    code, d, _ = _tune(capsys, "--plant", "pa2", "--plants", plant_file, "--law", "single", "--with-highpass",
                       "--plot", str(tmp_path))
    assert code == 0
    for key in ("gains", "hinf_open_dB", "hinf_closed_dB", "attenuation_dB", "stable_at_all_operating_points"):
        assert key in d
    assert set(d["attenuation_dB"]) >= {"mode1", "mode2", "mode3", "hinf"}
    assert d["stable_at_all_operating_points"] is True and d["feasible"] is True
    assert d["operating_times_s"] == [0.5, 1.0] and d["hold"] == "from file"
    assert d["hinf_closed_dB"] < d["hinf_open_dB"] == pytest.approx(14.60, abs=0.01)   # T/2 is in the file
    assert d["attenuation_dB"]["hinf"] == pytest.approx(d["hinf_open_dB"] - d["hinf_closed_dB"])
    assert d["margins"]["gain_margin_dB"] > 0 and d["upward_gain_margin"] >= 2.0
    assert d["thesis"]["gains"] == [4.0e3] and d["thesis"]["our_model_at_thesis_gains"]["stable_at_all_operating_points"] is False
    assert all(e["total_power_W"] > 0 for e in d["energy"])            # IFF dissipates
    assert len(d["plots"]) == 2 and all(p.endswith(".png") for p in d["plots"])
    assert all((tmp_path / p.split("/")[-1]).stat().st_size > 10_000 for p in d["plots"])


def test_tune_pure_iff_says_it_cannot_be_stable(capsys, plant_file):
    code, d, _ = _tune(capsys, "--plant", "pa2", "--plants", plant_file, "--law", "single")
    assert code == 0 and d["feasible"] is False and d["gains"] is None
    assert d["stable_at_all_operating_points"] is False and "--with-highpass" in d["message"]
    assert d["dc_diagnosis"][0]["dc_gain_positive"] == 6


def test_tune_as_thesis_reports_instability(capsys, plant_file):
    code, d, _ = _tune(capsys, "--plant", "pa2", "--plants", plant_file, "--law", "single", "--as-thesis")
    assert code == 0 and d["as_thesis"] is True and d["stable_at_all_operating_points"] is False
    bad = [r for r in d["per_operating_point"] if not r["stable"]]
    assert bad and all(r["max_real_part_rad_s"] > 0 and r["doubling_time_s"] > 0 for r in bad)


@pytest.mark.parametrize("args, text", [
    (["--gain-margin", "0.5"], "gain_margin: a factor >= 1"),
    (["--starts", "0"], "starts: need at least 1"),
    (["--highpass-hz", "-5"], "highpass_hz"),
    (["--law", "dvf", "--as-thesis"], "as_thesis: the thesis tuned single- and multi-gain IFF only"),
    (["--law", "ppf", "--method", "nlopt"], "method nlopt"),
    (["--plants", "/nonexistent.npz"], "plants '/nonexistent.npz' does not exist"),
    (["--plant", "pa1"], "not plant pa1"),
    (["--with-ctc"], "with_ctc"),
    (["--trajectory-stroke", "-3"], "trajectory_stroke_um must be positive"),
    (["--trajectory-stroke", "60", "--as-thesis"], "trajectory_stroke_um: applies to the default search"),
])
def test_tune_bad_input(capsys, plant_file, args, text):
    argv = ["--plant", "pa2", "--plants", plant_file] + args
    if "--plants" in args:
        argv = ["--plant", "pa2"] + args
    if "--plant" in args and "pa1" in args:
        argv = ["--plants", plant_file] + args
    code, _, err = _tune(capsys, *argv)
    assert code == 2 and text in err and "Traceback" not in err


def test_tune_keeps_the_stroke_along_the_motion_within_its_limit(capsys, plant_file, tmp_path):
    """--trajectory-stroke with the tensions of a run (--loop-tensions: a timeseries.npz with t and all
    18 tensions). A 40 N pulse on cable 9 like the one at the cycle's peak: the gain returned puts the
    stroke's peak at the limit (it grows with the gain; the unconstrained optimum is far above)."""
    t = np.arange(0.0, 1.5, 0.002)
    T = np.full((len(t), 18), 2.0)
    T[:, 8] += 40.0 * np.exp(-((t - 1.0) / 0.05) ** 2)
    path = tmp_path / "timeseries.npz"
    np.savez(path, t=t, tensions=T)
    code, d, _ = _tune(capsys, "--plant", "pa2", "--plants", plant_file, "--law", "single", "--with-highpass",
                       "--trajectory-stroke", "60", "--loop-tensions", str(path))
    assert code == 0 and d["feasible"] and d["stable_at_all_operating_points"]
    ts = d["trajectory_stroke"]
    assert ts["limit_um"] == 60.0 and ts["peak_um"] == pytest.approx(60.0, rel=3e-4)
    assert np.argmax(ts["peak_per_loop_um"]) == 2 and 0.95 < ts["peak_time_s"] < 1.1     # cable 9, the pulse
    code, _, err = _tune(capsys, "--plant", "pa2", "--plants", plant_file, "--loop-tensions", str(path))
    assert code == 2 and "trajectory_stroke_um" in err
    code, _, err = _tune(capsys, "--plant", "pa2", "--plants", plant_file, "--with-highpass", "--trajectory-stroke",
                         "60", "--loop-tensions", str(tmp_path / "missing.npz"))
    assert code == 2 and "loop tensions" in err and "missing.npz" in err


def test_an_operating_time_outside_the_motion_is_said(capsys):
    assert main(["tune", "manipulator", "--plant", "pa2", "--times", "0.2", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["warnings"] == ["t = 0.2 s is before the motion starts (0.5 s): the start pose is held "
                                           "(at rest)"]
    assert "tensdrake tune: warning: t = 0.2 s is before the motion starts" in err


def test_scenario_out_writes_a_scenario_that_runs_the_tuned_law(capsys, plant_file, tmp_path):
    f = tmp_path / "tuned.yaml"
    code, d, _ = _tune(capsys, "--plants", plant_file, "--plant", "pa2", "--with-highpass", "--scenario-out", str(f))
    assert code == 0
    s = load_scenario(str(f))
    assert d["scenario_out"] == str(f) and s.structure == "manipulator" and s.controller == "ctc+iff"
    assert s.loop.gains == d["gains"] and s.loop.cables == [7, 8, 9, 10, 11, 12] and s.sensor.highpass_hz == 5.0
    assert s.ctc.kp == load_scenario("thesis").ctc.kp          # the structure's preset around the tuned loop
    out = tmp_path / "run"
    assert main(["simulate", "manipulator", "--scenario", str(f), "--duration", "0.01", "--no-progress", "--json",
                 "--out", str(out)]) == 0
    assert load_scenario(str(out / "scenario.yaml")).loop.gains == d["gains"]
    # without the high-pass the law runs without it, and says so
    g = tmp_path / "bare.yaml"
    assert main(["tune", "manipulator", "--plants", plant_file, "--plant", "pa2", "--as-thesis", "--scenario-out",
                 str(g)]) == 0
    err = capsys.readouterr().err
    assert load_scenario(str(g)).sensor.highpass_hz == 0.0 and "without the force sensor's high-pass" in err
    assert "unstable at an operating point" in err                # the thesis's search returns an unstable loop


def test_scenario_out_with_compare_is_refused(capsys, plant_file, tmp_path):
    assert main(["tune", "manipulator", "--plants", plant_file, "--plant", "pa2", "--compare", "--scenario-out",
                 str(tmp_path / "x.yaml")]) == 2
    assert "tune one law" in capsys.readouterr().err and not (tmp_path / "x.yaml").exists()


def test_a_tuned_stroke_beyond_the_piezos_range_is_said(capsys, plant_file):
    code, d, err = _tune(capsys, "--plants", plant_file, "--plant", "pa2", "--with-highpass")
    assert code == 0 and 3 * d["rms_stroke_um"] > d["piezo_half_range_um"] == pytest.approx(60.0)
    assert any(w.startswith("3 x the tuned law's RMS stroke under Table 19's noise") and "--stroke-limit 60" in w
               for w in d["warnings"])
    assert "tensdrake tune: warning: 3 x the tuned law's RMS stroke" in err
    code, d, err = _tune(capsys, "--plants", plant_file, "--plant", "pa2", "--with-highpass", "--stroke-limit", "60")
    assert code == 0 and 3 * d["rms_stroke_um"] <= 60.0 * 1.001 and "RMS stroke" not in err
