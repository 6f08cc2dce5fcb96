"""tensdrake simulate with the chapter-8 station: complete outputs, a run reproduced from its scenario file,
bad input named in one line."""

import json

import numpy as np
import pytest

from tensdrake.cli import build_parser, cmd_simulate, main
from tensdrake.diagrams import scenario
from test_meshcat import animation_tracks  # the recording's decoder (base64 msgpack)

REQUIRED = ("sim_time_s", "wall_s", "max_tracking_error_m", "max_tracking_error_deg", "stroke_saturations",
            "min_tension_N", "iff_energy_J")


def test_cli_choices_are_the_stations():
    sim = next(a for a in build_parser()._actions if a.dest == "command").choices["simulate"]
    assert next(a for a in sim._actions if a.dest == "controller").choices == scenario.controllers()
    assert set(cmd_simulate.DISTURBANCES) == set(scenario.DISTURBANCES) - {"custom"}
    assert set(cmd_simulate.PRESETS) == set(scenario.preset_names())


def test_thesis_preset_run_writes_everything_and_reproduces_from_its_scenario(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    argv = ["simulate", "manipulator", "--duration", "0.03", "--no-progress", "--json"]
    html = tmp_path / "replay.html"
    assert main(argv + ["--preset", "thesis", "--disturbance", "pulse", "--out", str(a), "--record", str(html)]) == 0
    summary = json.loads(capsys.readouterr().out)
    ghost = animation_tracks(html.read_text())["/reference/platform"]   # the reference pose, as a ghost
    home = np.load(a / "timeseries.npz")["platform_pose"][0][3:]
    assert np.allclose(ghost[".position"][-1][1], home, atol=1e-9)
    for key in REQUIRED:
        assert key in summary
    assert summary["controller"] == "ctc+iff" and summary["disturbance"] == "pulse"
    assert sorted(p.name for p in a.iterdir()) == ["scenario.yaml", "summary.json", "timeseries.npz"]
    assert summary["files"]["recording"] == str(html)
    data = np.load(a / "timeseries.npz")
    for key in ("t", "q", "v", "q_reference", "tensions", "strokes", "power", "top_wrench"):
        assert key in data.files
    assert main(argv + ["--scenario", str(a / "scenario.yaml"), "--out", str(b)]) == 0
    again = np.load(b / "timeseries.npz")
    for key in data.files:
        assert np.array_equal(data[key], again[key]), key


@pytest.mark.parametrize("extra, what", [
    (["--preset", "thesis", "--scenario", "x.yaml"], "not both"),
    (["--gain", "-1"], "IFF gains must be finite and >= 0"),
    (["--scenario", "missing.yaml"], "does not exist"),
    (["--scenario", "notes.txt"], "--scenario"),
    (["--controller", "ctc", "--perturb", "0.01"], "--perturb"),
    (["--preset", "physical"], "runs structure 'manipulator-prestressed'"),
])
def test_bad_station_input_exits_2_with_one_line(tmp_path, capsys, extra, what):
    code = main(["simulate", "manipulator", "--duration", "0.01", "--no-progress", "--out", str(tmp_path / "o"),
                 *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and what in err[0], err
    assert not (tmp_path / "o").exists()
