"""A motion of one's own (the scenario's ``motion``): in joint space, as a pose path of a body on a free
joint, in cable-length space, or the chapter-8 motion as one instance; the station's CTC tracks it on
structures that are not in the catalog (tests/data)."""

import json
from pathlib import Path

import control
import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig

from tensdrake import catalog, prestress as ps
from tensdrake.cli import main
from tensdrake.diagrams import vibration_plants as vp
from tensdrake.diagrams.equilibrium import settle
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import MotionConfig, Scenario, ScenarioError, check_scenario, load_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.station_linearization import ctc_loop_plants
from tensdrake.diagrams.trajectory_loads import motion_from_config, reference_motion
from tensdrake.errors import TensdrakeError
from tensdrake.io import save_yaml
from tensdrake.trajectory import CoordinateMotion

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

DATA = Path(__file__).parent / "data"
PRISM3, PLATED = DATA / "prism3.yaml", DATA / "prism4_plated.yaml"


def test_a_joint_motion_follows_the_raised_cosine_with_exact_rates():
    """q = q_home + (amp / 2)(1 - cos(om (t - t0))); v and a against central differences of q (h = 1e-5 s:
    truncation ~1e-10, far below the 1e-6 tolerance)."""
    m = catalog.load(str(PRISM3))
    cfg = MotionConfig(kind="joints", start=0.1, period=0.5, cycles=1.0, coordinates=["J1.yaw", "J2.pitch"],
                       amplitudes=[0.02, -0.01])
    mo = motion_from_config(m, cfg)
    assert isinstance(mo, CoordinateMotion) and mo.platform is None
    t, h = 0.27, 1e-5
    s = mo.state(t)
    i, j = mo.q_names.index("J1.yaw"), mo.q_names.index("J2.pitch")
    phase = 2 * np.pi * (t - 0.1) / 0.5
    assert s.q[i] - mo.q_home[i] == pytest.approx(0.01 * (1 - np.cos(phase)), abs=1e-15)
    assert s.q[j] - mo.q_home[j] == pytest.approx(-0.005 * (1 - np.cos(phase)), abs=1e-15)
    q = lambda tt: mo.state(tt).q      # noqa: E731
    assert np.allclose(s.v, (q(t + h) - q(t - h)) / (2 * h), atol=1e-6)
    assert np.allclose(s.a, (mo.state(t + h).v - mo.state(t - h).v) / (2 * h), atol=1e-6)
    assert np.allclose(mo.state(0.05).q, mo.q_home) and np.allclose(mo.state(0.05).v, 0)          # before
    assert np.allclose(mo.state(0.7).q, mo.q_home) and np.allclose(mo.state(0.7).v, 0)            # after one cycle
    # the cable lengths are the structure's at q (the kinematics, an independent evaluation)
    assert np.allclose(s.lengths, m.cable_lengths(mo.fk.kin.node_positions(s.q)))


def test_a_pose_motion_moves_the_platform_by_its_path_exactly():
    m = catalog.load(str(PLATED))
    cfg = MotionConfig(kind="pose", start=0.0, period=1.0, amplitudes=[0, 0, 0.02, 0, 0, 0.004])
    mo = motion_from_config(m, cfg)
    s0, s = mo.state(0.0), mo.state(0.5)              # the peak: the full excursion
    assert mo.platform == "upper"
    assert s.position - s0.position == pytest.approx([0, 0, 0.004], abs=1e-12)
    assert s.euler_zyx_deg[0] - s0.euler_zyx_deg[0] == pytest.approx(np.degrees(0.02), abs=1e-9)
    with pytest.raises(TensdrakeError, match="not on a free joint"):
        motion_from_config(m, MotionConfig(kind="pose", body="S1", amplitudes=[0.01] + [0] * 5))


def test_the_chapter8_motion_is_one_instance():
    m = catalog.load("manipulator")
    mine, thesis = motion_from_config(m, MotionConfig()), reference_motion(m)
    assert np.allclose(mine.state(0.8).q, thesis.state(0.8).q, atol=1e-12)
    later = motion_from_config(m, MotionConfig(start=0.2, period=1.0))
    assert np.allclose(later.state(0.5).q, thesis.state(0.8).q, atol=1e-9)


@pytest.mark.parametrize("motion, what", [
    (MotionConfig(kind="circle"), "motion kind 'circle'"),
    (MotionConfig(kind="pose", amplitudes=[0.1]), "6 values"),
    (MotionConfig(kind="joints", coordinates=["J1.yaw"]), "one amplitude each"),
    (MotionConfig(kind="thesis", amplitudes=[0.1]), "start, period and cycles only"),
    (MotionConfig(kind="joints", period=0.0, coordinates=["a"], amplitudes=[1.0]), "motion period"),
])
def test_bad_motions_are_one_line(motion, what):
    with pytest.raises(ScenarioError, match=what):
        check_scenario(Scenario(motion=motion))


def test_without_a_motion_of_its_own_the_refusal_says_where_the_trees_differ_and_what_to_give(capsys):
    """The chapter-8 motion on another joint tree: one line naming the first coordinate that differs (not
    two identical prefixes) and the scenario's motion as the way out."""
    assert main(["trajectory", str(PLATED), "--time", "0.7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not have the joint tree" in err[0]
    assert "coordinate 7 is J1.roll vs U1.x" in err[0] and "a motion of its own" in err[0]


def test_ctc_tracks_the_plated_prisms_own_pose_motion(tmp_path):
    """The CTC along the upper plate's own pose path (4 mm up, 1.1 deg yaw) on the settled plated prism,
    tension-only, every cable driven: the plate follows within 0.1 mm and every cable stays taut."""
    path = tmp_path / "plated.yaml"
    save_yaml(settle(catalog.load(str(PLATED))).model, path)
    s = Scenario(structure=str(path), bilateral=False, duration=0.4, controller="ctc",
                 plant=MultibodyPlantConfig(time_step=2e-4),
                 motion=MotionConfig(kind="pose", start=0.05, period=0.3, amplitudes=[0, 0, 0.02, 0, 0, 0.004]))
    s.ctc.drive_loop_cables = True
    r = run(build_station(s), progress=False)
    assert r.summary["complete"] and r.summary["max_tracking_error_m"] < 1e-4
    assert r.summary["min_tension_N"] > 10.0
    ref = r.series["q_reference"]
    z = r.q_names.index("top.z")
    assert ref[:, z].max() - ref[:, z].min() == pytest.approx(0.004, rel=1e-3)   # the reference moved


def test_the_plant_without_strut_spins_has_the_same_frequency_response(monkeypatch):
    """A ball-jointed strut's spin about its own axis moves no node: the vibration plant drops it (a
    double pole at 0 no cable reaches); the input-output map is the full plant's to 1e-6 relative (the full
    plant's spins sit at +-3e-3 rad/s instead of 0 from round-off in the mass matrix, which moves its
    response by ~1e-7)."""

    m = settle(catalog.load(str(PLATED))).model
    op = vp.model_operating_point(m)
    reduced = vp.vibration_plant(m, op, "pa2")
    monkeypatch.setattr(vp, "_without_still_directions", lambda *a: a[6:10])   # (A, B, C, states) as they are
    full = vp.vibration_plant(m, op, "pa2")
    assert full.nstates - reduced.nstates == 8                      # 4 struts: a q and a v each
    w = 2 * np.pi * np.array([1.0, 7.0, 50.0, 300.0])
    a, b = control.frequency_response(reduced, w).fresp, control.frequency_response(full, w).fresp
    assert np.abs(a - b).max() <= 1e-6 * np.abs(b).max()
    assert np.all(np.linalg.eigvals(reduced.A).real < 0)            # no pole left at s = 0


def test_commands_along_the_motion_take_the_scenarios(tmp_path, capsys):
    """trajectory, modes --time and plant along a motion of one's own (--scenario): the plate at the
    peak of its pose path, operating times at the motion's start and quarter periods."""

    plated, prism = tmp_path / "plated.yaml", tmp_path / "prism.yaml"
    save_yaml(settle(catalog.load(str(PLATED))).model, plated)
    save_yaml(settle(catalog.load(str(PRISM3))).model, prism)
    f = tmp_path / "pose.yaml"
    f.write_text(f"structure: {plated}\nmotion: {{kind: pose, start: 0.1, period: 0.4, amplitudes: [0, 0, 0, 0, 0, 0.004]}}\n")
    assert main(["trajectory", str(plated), "--scenario", str(f), "--time", "0.0", "--json"]) == 0
    home = json.loads(capsys.readouterr().out)
    assert main(["trajectory", str(plated), "--scenario", str(f), "--time", "0.3", "--json"]) == 0
    peak = json.loads(capsys.readouterr().out)
    assert peak["position_m"][2] - home["position_m"][2] == pytest.approx(0.004, abs=1e-12)
    assert main(["modes", str(plated), "--scenario", str(f), "--time", "0.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["time_s"] == 0.2
    g = tmp_path / "joints.yaml"
    g.write_text(f"structure: {prism}\nmotion: {{kind: joints, start: 0.1, period: 1.0, coordinates: [J1.yaw, J2.yaw, "
                 f"J3.yaw], amplitudes: [0.02, 0.02, 0.02]}}\n")
    assert main(["plant", str(prism), "--plant", "pa2", "--body", "S1", "--scenario", str(g), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["operating_times_s"] == pytest.approx([0.1, 0.35, 0.6, 0.85, 1.1])
    assert all(np.isfinite(d["hinf_dB_per_op"]))


def test_prestress_along_the_plated_prisms_own_motion(tmp_path, capsys):
    """The prestress study along a scenario's motion (the plated prism's pose path): a design exists with
    cables added (at a 90 N floor), the added cables copy the passive cables (the prism has no spool cable),
    and the conditioning is that of the directions that move a node (a ball-jointed strut's spin, which no
    cable sees and no motion asks for, made it 1e-18)."""

    plated = tmp_path / "plated.yaml"
    model = settle(catalog.load(str(PLATED))).model
    save_yaml(model, plated)
    passive = next(c for c in model.cables if c.actuation == "passive")
    assert ps.spool_template(model) == passive
    f = tmp_path / "pose.yaml"
    f.write_text(f"structure: {plated}\nmotion: {{kind: pose, start: 0.05, period: 0.5, "
                 f"amplitudes: [0, 0, 0.02, 0, 0, 0.004]}}\n")
    code = main(["prestress", str(plated), "--pose", "home", "--scenario", str(f), "--min-tension", "90",
                 "--samples", "5", "--check-samples", "10", "--dense-samples", "21", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["feasible"] and d["holds_motion"] and d["motion"] == "pose"
    assert d["added_count"] >= 1 and d["allocated_min_tension_N"] >= 90.0 - 1e-6
    assert d["conditioning"] > 1e-3
    assert main(["prestress", str(plated), "--pose", "home", "--scenario", str(f), "--motion", "joints"]) == 2
    assert "a scenario brings its own motion" in capsys.readouterr().err


def test_tune_with_ctc_says_when_the_ctc_closed_plant_is_itself_unstable(tmp_path, capsys):
    """The plated prism's continuous CTC along its pose path, linearised with the loops open, has slow
    right-half-plane poles (~0.1 1/s: the eigenvalues of the plant, checked here on their own): no loop
    gain is found, and the answer says that the plant is unstable without the loop (before: only that no
    gain was stable)."""

    plated = tmp_path / "plated.yaml"
    save_yaml(settle(catalog.load(str(PLATED))).model, plated)
    f = tmp_path / "pose.yaml"
    f.write_text(f"structure: {plated}\nbilateral: false\ncontroller: ctc+iff\nctc: {{drive_loop_cables: true}}\n"
                 f"motion: {{kind: pose, start: 0.05, period: 0.5, amplitudes: [0, 0, 0.02, 0, 0, 0.004]}}\n"
                 f"sensor: {{start: settled}}\n")
    plants, _ = ctc_loop_plants([0.05], load_scenario(str(f)))
    largest = float(np.linalg.eigvals(plants[0].A).real.max())
    assert largest > 1e-2
    assert main(["tune", str(plated), "--scenario", str(f), "--plant", "pa2", "--with-ctc", "--times", "0.05",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert not d["feasible"] and "the plant itself is unstable without the loop at 1 of 1" in d["message"]
    assert f"largest real part {largest:.3g} 1/s" in d["message"]
