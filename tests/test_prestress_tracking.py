"""manipulator-prestressed on the ch. 8 motion: where the thesis's cable-length command from another
home passes a fold of the length map (why the earlier design and its tension-only CTC failed), and the
tension-only closed loop on the joint-space motion (the `physical` preset at the full amplitude)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from tensdrake import catalog, prestress as ps
from tensdrake.cli import main
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.trajectory_loads import check_times, motion_loads, reference_motion
from tensdrake.kinematics import Kinematics

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


@pytest.fixture(scope="module")
def design():
    return catalog.load("manipulator-prestressed")


@pytest.fixture(scope="module")
def length_design():
    """The earlier design, for the cable-length command from its home (catalog.LENGTH_COMMAND_POSE)."""
    thesis = catalog.load("manipulator")
    moved = ps.model_at_pose(thesis, ps.StagePose.from_vector(catalog.LENGTH_COMMAND_POSE).q(thesis))
    return ps.prestressed_model(moved, catalog.LENGTH_COMMAND_CABLES, 10.0)


def test_length_command_from_another_home_passes_a_fold(length_design):
    """The cable-length command ("lengths") from the earlier design's home passes within 4e-4
    (sigma_min/sigma_max) of a singular length map at t ~ 0.566 s; there no tension-only distribution with
    cables <= 1 kN balances the loads (margin LP infeasible), and 100 evenly spaced check instants are >= 2 ms
    away from it. The thesis home stays 20x better conditioned along its own motion (8.3e-3 at its worst,
    the peak)."""
    motion = reference_motion(length_design, motion="lengths")
    cond, at = ps.length_map_conditioning(motion, np.linspace(0.555, 0.575, 21))
    assert cond < 1e-3 and 0.56 <= at <= 0.57
    margin = ps.tension_margin(length_design, motion_loads(length_design, [at], motion=motion))
    assert not np.isfinite(margin.best_min_tension[0])
    assert np.min(np.abs(check_times(motion, 100) - at)) > 2e-3
    thesis = catalog.load("manipulator")
    c_thesis, _ = ps.length_map_conditioning(reference_motion(thesis), np.linspace(0.5 + 1e-9, 1.0, 26))
    assert c_thesis > 20 * cond and c_thesis > 8e-3


def test_joint_motion_from_there_has_the_thesis_speeds(length_design):
    """The joint-space motion from the same home: the top platform's speed is the thesis's (1.04 m/s at
    most, not the command's 5.8 m/s at the fold), and its coordinate accelerations too (45.7 at most)."""
    s = reference_motion(length_design, motion="joints").sample(np.linspace(0.555, 0.575, 21))
    r = reference_motion(catalog.load("manipulator")).sample(np.linspace(0.555, 0.575, 21))
    np.testing.assert_allclose(s.velocity, r.velocity, atol=1e-12)
    assert np.max(np.linalg.norm(s.velocity, axis=1)) < 1.1 and np.max(np.abs(s.a)) < 50


def test_preset_motion_is_well_conditioned_and_held_in_tension_densely(design):
    """The physical preset's motion (the joint-space motion at its CTC amplitude, now the full one): all
    23 cables' Jacobian conditioned every 5 ms of the half cycle (8.6e-3 at its worst, measured every 1 ms),
    and every cable can be kept >= the design floor (100 N) every 5 ms and every 2 ms around the margin's
    worst instant (the 100-instant check: tests/test_prestress.py)."""
    amp = load_scenario("physical").ctc.amplitude
    assert amp == 1.0
    motion = reference_motion(design, amp)
    times = np.linspace(0.5 + 1e-9, 1.0, 101)
    loads = motion_loads(design, times, motion=motion)
    cond, _ = ps.jacobian_conditioning(Kinematics(design), loads.q, times)
    assert cond > 1e-3
    worst, at = ps.tension_margin(design, loads).worst
    assert worst >= catalog.PRESTRESSED_T_MIN
    near = np.clip(at + 2e-3 * np.arange(-5, 6), 0.5 + 1e-9, 1.5 - 1e-9)
    assert ps.tension_margin(design, motion_loads(design, near, motion=motion)).worst[0] >= catalog.PRESTRESSED_T_MIN


def test_physical_preset_tracks_with_no_cable_slack(design):
    """The `physical` preset (tension-only cables, the CTC's QP over every cable with t >= 100 N, IFF on
    cables 7-12 with the sensor and stroke limits) at the full amplitude over the whole 1.5 s: it tracks
    the reference (0.28 mm, 0.07 deg measured) and no cable goes slack (every logged tension >= 76 N
    measured; asserted >= 10 N, the issue's floor); the allocation never misses its bounds."""

    s = load_scenario("physical")
    assert s.structure == "manipulator-prestressed" and not s.bilateral and s.ctc.t_min >= 5.0
    r = run(build_station(replace(s, duration=1.5)), progress=False)
    sm = r.summary
    assert sm["complete"] and sm["sim_time_s"] == pytest.approx(1.5)
    assert sm["max_tracking_error_m"] < 1e-3 and sm["max_tracking_error_deg"] < 0.2
    assert sm["ctc"]["allocation_misses"] == 0
    assert sm["min_tension_N"] > 10.0       # every cable taut at every logged sample
    assert np.min(r.series["tensions"]) > 10.0


def test_cli_lengths_motion_from_the_design_home(capsys):
    """`tensdrake prestress --motion lengths`: the thesis's cable-length command from the design's home is
    another motion, and no set of candidate cables holds it (exit 1, said in the JSON); a bad amplitude is
    one line, exit 2."""
    assert main(["prestress", "manipulator", "--samples", "3", "--check-samples", "5", "--motion", "lengths",
                 "--dense-samples", "21", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["motion"] == "lengths" and not d["feasible"] and "no set of the 36 candidate cables" in d["message"]
    assert main(["prestress", "manipulator", "--amplitude", "0"]) == 2
    assert "amplitude (x the thesis's motion) must be positive" in capsys.readouterr().err


def test_tune_at_the_model_prestress(capsys):
    """`tensdrake tune --hold model`: the IFF gain of manipulator-prestressed at its home held by its own
    rest lengths (tension-only prestress; the linearisation checks they hold it); stable with margin. The
    thesis model has no rest lengths of its own: one line, exit 2."""
    assert main(["tune", "manipulator-prestressed", "--plant", "pa2", "--hold", "model", "--with-highpass",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["hold"] == "model" and d["feasible"] and d["stable_at_all_operating_points"]
    assert d["gains"][0] > 0 and d["upward_gain_margin"] >= 2.0 and d["hinf_closed_dB"] < d["hinf_open_dB"]
    assert main(["tune", "manipulator", "--hold", "model"]) == 2
    err = capsys.readouterr().err
    assert "no rest length" in err and len(err.strip().splitlines()) == 1
