"""A structure of one's own end to end, from the command line: the 3-strut prism of the shipped template
(ground ball joints, 3 piezo verticals) and the 4-strut plated prism (welded lower plate, free upper
plate, 4 piezo verticals), settled, then simulated with the CTC along a motion of their own, IFF on their
piezo cables and a disturbance sized for them, and reported by `demo --scenario`. The other steps
(statics, modes, place, tune, attenuation, faults) are each tested on the same structures in
test_structure_tools, test_own_loops, test_attenuation_any_structure and test_faults_any_structure."""

import json
from pathlib import Path

import numpy as np
import pytest

from tensdrake import schema
from tensdrake.cli import main

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    """Both structures written from files (the prism from the template itself) and settled by the CLI."""
    folder = tmp_path_factory.mktemp("own")
    (folder / "prism3.yaml").write_text(schema.template_text())
    (folder / "plated.yaml").write_text((DATA / "prism4_plated.yaml").read_text())
    for name in ("prism3", "plated"):
        assert main(["settle", str(folder / f"{name}.yaml"), "--out", str(folder / f"{name}_settled.yaml")]) == 0
    return folder


def _run(folder, scenario_text, name, capsys):
    f = folder / f"{name}.yaml"
    f.write_text(scenario_text)
    out = folder / f"{name}_run"
    code = main(["simulate", str(folder / scenario_text.split("structure: ")[1].split("\n")[0]), "--scenario", str(f),
                 "--no-progress", "--json", "--out", str(out)])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


def test_the_plated_prism_tracks_its_own_pose_path_with_iff_under_its_pulse(settled, capsys):
    code, d, err = _run(settled, (
        "structure: plated_settled.yaml\nbilateral: false\nduration: 0.6\ncontroller: ctc+iff\n"
        "plant: {time_step: 2.0e-4}\nctc: {drive_loop_cables: true}\n"
        "motion: {kind: pose, start: 0.05, period: 0.5, amplitudes: [0, 0, 0.02, 0, 0, 0.004]}\n"
        "loop: !IffLoop {cables: [1, 2, 3, 4], gains: [46.2]}\nsensor: {start: settled}\n"
        "top_wrench: {pulse: {amplitude: 10.0, start: 0.3, duration: 0.02, direction: [1.0, 0.0, 0.0]}}\n"),
        "plated_full", capsys)
    assert code == 0 and d["complete"] and d["bilateral"] is False
    assert d["max_tracking_error_m"] < 2e-3 and d["min_tension_N"] > 10.0       # tracked, every cable taut
    assert d["stroke_saturations"] == 0
    # the verdicts are the run's own: a loop that put energy in is said, one that took it out is not
    assert ("injected" in err) == (d["iff_energy_J"] < 0)
    # the same gain at rest takes energy out (test_own_loops); here the loop also answers the motion's tension
    # swing, below the force high-pass's corner: said as such, with the strokes' stored share, and no
    # instability claimed
    assert d["iff_energy_J"] < 0 and "while the CTC moved the structure" in err and "below the force sensor's high-pass" in err
    assert d["iff_energy_stored_J"] < 0 and "start tensions' work on the strokes' net change" in err


def test_the_prism_tracks_its_own_joint_motion_with_iff_under_a_pulse_on_a_strut(settled, capsys):
    code, d, err = _run(settled, (
        "structure: prism3_settled.yaml\nbilateral: false\nduration: 0.6\ncontroller: ctc+iff\n"
        "disturbed_body: S1\nplant: {time_step: 2.0e-4}\n"
        "ctc: {cables: [4, 5, 6, 7, 8, 9], drive_loop_cables: true, loop_strokes: compensated}\n"
        "motion: {kind: joints, start: 0.05, period: 0.5, coordinates: [J1.yaw, J2.yaw, J3.yaw], "
        "amplitudes: [0.01, 0.01, 0.01]}\n"
        "loop: !IffLoop {cables: [7, 8, 9], gains: [39.8]}\nsensor: {start: settled}\n"
        "top_wrench: {pulse: {amplitude: 0.5, start: 0.2, duration: 0.01, direction: [1.0, 0.0, 0.0]}}\n"),
        "prism3_full", capsys)
    assert code == 0 and d["complete"] and d["min_tension_N"] > 0.0
    ts = np.load(settled / "prism3_full_run" / "timeseries.npz")
    assert ts["q_reference"].shape[1] == 9 and np.ptp(ts["q_reference"][:, 2]) == pytest.approx(0.01, rel=1e-3)
    assert "body_velocity" in ts.files
    # IFF on the cables the CTC also drives fights the motion's tension swing: the run says so
    assert ("injected" in err) == (d["iff_energy_J"] < 0)
    assert ("reached their limit" in err) == (d["stroke_saturations"] > 0)


def test_demo_reports_a_users_scenario(settled, tmp_path, capsys):
    f = settled / "plated_demo.yaml"
    f.write_text("structure: plated_settled.yaml\nbilateral: false\nduration: 0.2\ncontroller: iff\n"
                 "plant: {time_step: 2.0e-4}\nloop: !IffLoop {cables: [1, 2, 3, 4], gains: [46.2]}\n"
                 "sensor: {start: settled}\n"
                 "top_wrench: {pulse: {amplitude: 10.0, start: 0.03, duration: 0.02, direction: [1.0, 0.0, 0.0]}}\n")
    out = tmp_path / "report"
    assert main(["demo", "--scenario", str(f), "--quick", "--no-progress", "--json", "--out", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)["figures"]
    assert d["skipped"] == ["tracking (the scenario has no CTC)"]
    assert d["tuning"]["stable_at_all_operating_points"] and d["tuning"]["gains"][0] == pytest.approx(46.19, rel=1e-3)
    assert d["attenuation"]["attenuation_percent"]["x"]["u"] > 30
    html = (out / "index.html").read_text()
    assert "Open against closed loop under its own disturbance" in html and "not excited" in html
