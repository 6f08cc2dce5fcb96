"""The fault campaign on structures that are not in the catalog (tests/data): every verdict is judged
against the undisturbed run of the same scenario (node positions, tensions, kinetic energy), so a
collapse is never "kept". The judge itself against hand-made series with known answers."""

import json
from pathlib import Path

import numpy as np
import pytest

from tensdrake.cli import main
from tensdrake.diagrams.experiments import faults as fx
from tensdrake.sweep import SerialExecutor

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

DATA = Path(__file__).parent / "data"
PRISM3, PLATED = DATA / "prism3.yaml", DATA / "prism4_plated.yaml"


def scenario(tmp_path, structure, **extra) -> str:
    lines = [f"structure: {structure}", "bilateral: false", "plant: {time_step: 2.0e-4}"]
    lines += [f"{k}: {v}" for k, v in extra.items()]
    path = tmp_path / f"{Path(structure).stem}_scenario.yaml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


# -- the judge, on series whose answers are known -------------------------------------------------

def _record(nodes, tensions, energy, snapped=(), complete=True, bilateral=False):
    t = np.linspace(0.0, 1.0, len(nodes))
    return {"fault_time_s": 0.5, "complete": complete, "bilateral": bilateral, "snapped": list(snapped),
            "iff_stable": True, "pose_limit_m": 0.02, "pose_limit_deg": 10.0, "stored_energy_J": 1.0,
            "_series": {"t": t, "nodes": np.asarray(nodes, float), "rotations": np.zeros((len(t), 0, 3, 3)),
                        "tensions": np.asarray(tensions, float), "kinetic_energy": np.asarray(energy, float)}}


def test_judge_measures_against_the_undisturbed_run():
    n = 101
    still = np.zeros((n, 2, 3))
    taut = np.full((n, 3), 50.0)
    calm = np.full(n, 1e-3)
    base = _record(still, taut, calm)
    moved = still.copy()
    moved[60:, 1, 2] = -0.03                       # a node drops 30 mm after the fault
    r = fx.judge(_record(moved, taut, calm), base)
    assert r["pose_deviation_m"] == pytest.approx(0.03) and not r["kept_pose"] and not r["kept"]
    moved[60:, 1, 2] = -0.01                       # 10 mm: within the 20 mm limit
    r = fx.judge(_record(moved, taut, calm), base)
    assert r["kept_pose"] and r["kept"]
    before = still.copy()
    before[:50, 0, 0] = 0.5                        # differences before the fault are not the fault's
    assert fx.judge(_record(before, taut, calm), base)["pose_deviation_m"] == 0.0


def test_judge_counts_cables_left_slack_but_not_the_snapped_one():
    n = 101
    still, calm = np.zeros((n, 2, 3)), np.full(n, 1e-3)
    base = _record(still, np.full((n, 3), 50.0), calm)
    t = np.full((n, 3), 50.0)
    t[55:, 0] = 0.0                                # cable 1 snapped at the fault
    t[95:, 2] = 0.0                                # cable 3 slack at the end
    t[60:70, 1] = 0.0                              # cable 2 slack for a while, taut again
    r = fx.judge(_record(still, t, calm, snapped=[1]), base)
    assert r["slack_cables"] == [3] and r["slackened_cables"] == [2, 3] and not r["kept"]
    assert fx.judge(_record(still, t, calm, snapped=[1], bilateral=True), base)["slack_cables"] == []


def test_judge_calls_a_structure_left_swinging_not_calm():
    n = 101
    still, taut = np.zeros((n, 2, 3)), np.full((n, 3), 50.0)
    base = _record(still, taut, np.full(n, 1e-3))
    # the floor: ENERGY_FLOOR x 1 J stored = 10 mJ; ENERGY_GROWTH x it = 0.1 J
    assert fx.judge(_record(still, taut, np.full(n, 0.09)), base)["calm"]
    r = fx.judge(_record(still, taut, np.full(n, 0.11)), base)
    assert not r["calm"] and not r["kept"]


# -- the campaign on the 3-strut prism of the template -------------------------------------------

@pytest.fixture(scope="module")
def prism3_campaign(tmp_path_factory):
    s = scenario(tmp_path_factory.mktemp("p3"), PRISM3.resolve())
    return fx.experiment([s], duration=0.15, fault_time=0.05, only=["snap-1", "snap-7"],
                         executor=SerialExecutor(), progress=False)


def test_a_snapped_vertical_collapses_the_prism_and_is_not_kept(prism3_campaign):
    rec = {r["id"]: r for r in prism3_campaign["faults"]}
    assert list(rec) == ["baseline", "snap-1", "snap-7"]
    assert rec["baseline"]["kept"] and rec["baseline"]["pose_deviation_m"] == 0.0
    collapse = rec["snap-7"]
    # the monitor has no reference to stop it (no motion, no platform): the run completes, and only
    # the comparison with the undisturbed run sees the top fall
    assert collapse["complete"] and collapse["stopped"] is None
    assert collapse["pose_deviation_m"] > 0.05 and not collapse["kept_pose"] and not collapse["kept"]
    assert collapse["slack_cables"], "the top cables and the other verticals unload"
    assert prism3_campaign["settings"]["loop_cable"] == {"prism3_scenario": None}   # no loop: no device faults


def test_a_snapped_ground_cable_changes_nothing(prism3_campaign):
    """C1 joins two ball-joint points fixed to the ground: its tension acts on no body."""
    r = {r["id"]: r for r in prism3_campaign["faults"]}["snap-1"]
    assert r["kept"] and r["pose_deviation_m"] < 1e-9 and r["slack_cables"] == []


def test_a_passive_scenario_has_no_device_faults(tmp_path):
    s = scenario(tmp_path, PRISM3.resolve())
    assert [t["id"] for t in fx.tasks(s, duration=0.1, fault_time=0.05)] == ["baseline"] + [f"snap-{k}" for k in range(1, 10)]
    with pytest.raises(fx.ExperimentError, match="need a vibration loop"):
        fx.tasks(s, duration=0.1, fault_time=0.05, cable=7)


# -- the plated prism with IFF on its four piezo verticals, from the command line -------------------

def test_cli_campaign_on_the_plated_prism_with_iff(tmp_path, capsys):
    s = scenario(tmp_path, PLATED.resolve(), controller="iff", loop="!IffLoop {cables: [1, 2, 3, 4], gains: [70.0]}")
    out = tmp_path / "o"
    argv = ["experiment", "faults", "--scenario", s, "--duration", "0.15", "--fault-time", "0.05",
            "--only", "snap-13,sensor-zero", "--workers", "1", "--no-progress", "--json", "--out", str(out)]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    rec = {r["id"]: r for r in data["faults"]}
    assert list(rec) == ["baseline", "snap-13", "sensor-zero"]
    assert data["settings"]["loop_cable"] == {"prism4_plated_scenario": 1}        # the scenario's first loop cable
    tie = rec["snap-13"]                    # a tie of the upper plate: its neighbours' hangers unload
    assert not tie["kept"] and tie["slack_cables"] and tie["pose_deviation_m"] > 1e-3
    assert rec["sensor-zero"]["kept"] and rec["sensor-zero"]["iff_stable"]
    assert sorted(p.name for p in out.iterdir()) == ["faults.json", "faults.md", "scenario_prism4_plated_scenario.yaml"]


def test_the_motion_start_is_the_scenarios_own(tmp_path):
    s = scenario(tmp_path, PRISM3.resolve(), controller="ctc",
                 motion="{kind: joints, start: 0.05, period: 0.5, coordinates: [J1.yaw], amplitudes: [0.01]}")
    assert fx.motion_start(s) == 0.05
    assert fx.motion_start("thesis") == 0.5 and fx.motion_start(scenario(tmp_path, PRISM3.resolve())) is None
