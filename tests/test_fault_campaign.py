"""The fault campaign: through the sweep runner, bit-identical twice (in this process and in a spawned
worker), the CLI's JSON and files, bad settings named. Short runs (0.03 s, faults at 0.01 s)."""

import json

import pytest

from tensdrake.cli import build_parser, main
from tensdrake.cli.experiment_faults import _text
from tensdrake.diagrams.experiments import faults as fx
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.sweep import SerialExecutor

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

CASES = ["baseline", "snap-2", "sensor-noisy", "piezo-dead"]
SHORT = dict(duration=0.03, fault_time=0.01)


@pytest.fixture(scope="module")
def serial():
    return fx.experiment(["thesis-ctc"], only=CASES, executor=SerialExecutor(), progress=False, **SHORT)


def test_the_campaign_is_bit_identical_twice(serial):
    again = fx.experiment(["thesis-ctc"], only=CASES, executor=SerialExecutor(), progress=False, **SHORT)
    assert again["faults"] == serial["faults"]
    rec = {r["id"]: r for r in serial["faults"]}
    assert list(rec) == CASES and rec["baseline"]["rms_tracking_vs_baseline"] == 1.0
    assert all(r["kept_pose"] and r["iff_stable"] and r["stopped"] is None for r in serial["faults"])
    assert rec["snap-2"]["fault"] == "cable 2 snaps" and rec["snap-2"]["rms_tracking_vs_baseline"] > 1.0


def test_cli_writes_the_table_and_json_and_a_spawned_worker_agrees(serial, tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["experiment", "faults", "--preset", "thesis-ctc", "--duration", "0.03", "--fault-time", "0.01",
            "--only", ",".join(CASES), "--workers", "1", "--no-progress", "--json", "--out", str(out)]
    assert main(argv) == 0                           # the process pool of run_sweep (one spawned worker)
    data = json.loads(capsys.readouterr().out)
    for r in data["faults"]:
        assert {"fault", "kept_pose", "max_tracking_error_m", "iff_stable"} <= set(r)
    assert data["faults"] == json.loads(json.dumps(serial["faults"]))
    assert sorted(p.name for p in out.iterdir()) == ["faults.json", "faults.md", "scenario_thesis-ctc.yaml"]
    assert json.loads((out / "faults.json").read_text())["faults"] == data["faults"]
    assert (out / "faults.md").read_text().count("\n") == 2 + len(CASES)


def test_every_snap_and_device_fault_is_a_case():
    ids = [t["id"] for t in fx.tasks("thesis-ctc", **SHORT)]
    assert ids == ["baseline"] + [f"snap-{k}" for k in range(1, 19)] + list(fx.DEVICE_FAULTS)
    assert len(fx.tasks("physical", **SHORT)) == 1 + 23 + 6           # manipulator-prestressed: 23 cables


@pytest.mark.parametrize("extra, what", [
    (["--only", "snap-19"], "unknown case 'snap-19'"),
    (["--fault-time", "0.5"], "fault time 0.5 s: must be in"),
    (["--cable", "3"], "cable 3: the sensor/piezo faults need a loop cable"),
    (["--workers", "0"], "worker processes must be a positive integer"),
    (["--gain", "-1"], "IFF gain (m/s) must be >= 0"),
])
def test_bad_campaign_settings_are_one_line(extra, what, tmp_path, capsys):
    argv = ["experiment", "faults", "--preset", "thesis-ctc", "--duration", "0.3", "--out", str(tmp_path / "x")] + extra
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0]
    assert not (tmp_path / "x" / "faults.json").exists()


def test_the_default_duration_is_the_presets_whole_motion():
    args = build_parser().parse_args(["experiment", "faults", "--out", "o"])
    assert args.duration is None
    t = fx.tasks("thesis-ctc", args.duration, only=["baseline"])[0]
    end = fx.motion_start("thesis-ctc") + 1.0           # the ch. 8 motion: one 1 s cycle from 0.5 s
    assert t["duration_s"] == load_scenario("thesis-ctc").duration >= end


def test_a_fault_without_effect_is_said():
    # runs that end long before the motion (0.5 s): a piezo dying for the last 50 ms of an idle loop leaves
    # the row as the baseline's (the largest error is the start's); a snapped cable does not
    r = fx.experiment(["thesis-ctc"], only=["baseline", "snap-2", "piezo-dead"], executor=SerialExecutor(),
                      progress=False, duration=0.15, fault_time=0.1)
    rec = {x["id"]: x for x in r["faults"]}
    assert rec["piezo-dead"]["no_effect"] is True and rec["snap-2"]["no_effect"] is False
    assert rec["baseline"]["no_effect"] is None
    assert len(r["warnings"]) == 1 and "piezo 7 dead had no effect" in r["warnings"][0]
    assert "before the motion starts at 0.5 s" in r["warnings"][0] and "cable 2" not in r["warnings"][0]
    assert "yes (no effect)" in fx.table(r["faults"])


def test_a_baseline_whose_loop_injects_energy_is_said():
    r = fx.experiment(["thesis-ctc"], only=["baseline"], executor=SerialExecutor(), progress=False, duration=0.03,
                      fault_time=0.01, gain=1e12)
    assert r["faults"][0]["iff_energy_J"] < 0
    # the monitor did not stop it: no claim of instability, the causes the scenario allows instead
    w = next(w for w in r["warnings"] if "baseline's vibration loop put" in w)
    assert ("judged against an unstable loop" in w) == (not r["faults"][0]["iff_stable"])
    assert r["faults"][0]["iff_stable"] <= ("a gain outside its dissipative range" in w)


def test_the_heading_names_the_loop_cable_per_preset_only_when_there_are_several():
    s = {"presets": ["thesis"], "loop_cable": {"thesis": 7}, "duration_s": {"thesis": 1.5}, "fault_time_s": 0.1,
         "pose_limit_m": 0.02, "pose_limit_deg": 10}
    assert "device faults on loop cable 7;" in _text({"settings": s, "faults": [], "files": {}})
    s = dict(s, presets=["thesis", "physical"], loop_cable={"thesis": 7, "physical": 8},
             duration_s={"thesis": 1.5, "physical": 1.5})
    assert "device faults on loop cable 7 (thesis), 8 (physical);" in _text({"settings": s, "faults": [], "files": {}})
