"""manipulator-prestressed on the ch. 8 command: where the full command from its home passes a fold of
the length map (why the tension-only CTC lost it), and the tension-only closed loop on the motion the
design covers (the `physical` preset)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tensdrake import catalog, prestress as ps


@pytest.fixture(scope="module")
def design():
    return catalog.load("manipulator-prestressed")


def test_full_command_from_the_design_home_passes_a_fold(design):
    """At full amplitude the command from the design home passes within 4e-4 (sigma_min/sigma_max) of a
    singular length map at t ~ 0.566 s; there no tension-only distribution with cables <= 1 kN balances
    the loads (margin LP infeasible), and the 100 evenly spaced check instants are >= 2 ms away from it.
    The thesis home stays 20x better conditioned along its own motion (8.3e-3 at its worst, the peak)."""
    from diagrams.trajectory_loads import check_times, motion_loads, reference_motion
    motion = reference_motion(design)
    cond, at = ps.length_map_conditioning(motion, np.linspace(0.555, 0.575, 21))
    assert cond < 1e-3 and 0.56 <= at <= 0.57
    margin = ps.tension_margin(design, motion_loads(design, [at], motion=motion))
    assert not np.isfinite(margin.best_min_tension[0])
    assert np.min(np.abs(check_times(motion, 100) - at)) > 2e-3
    thesis = catalog.load("manipulator")
    c_thesis, _ = ps.length_map_conditioning(reference_motion(thesis), np.linspace(0.5 + 1e-9, 1.0, 26))
    assert c_thesis > 20 * cond and c_thesis > 8e-3


def test_preset_motion_is_clear_of_the_fold_and_held_in_tension(design):
    """The physical preset's motion (amplitude x its CTC setting): conditioned every 5 ms of the half
    cycle, and every tension >= 10 N at 100 evenly spaced instants by inverse dynamics (the allocation
    QP's tensions, and the max-min LP's floor, independently of the MILP)."""
    from diagrams.station import load_scenario
    from diagrams.trajectory_loads import check_times, motion_loads, reference_motion
    amp = load_scenario("physical").ctc.amplitude
    assert 0 < amp < 1
    motion = reference_motion(design, amp)
    cond, _ = ps.length_map_conditioning(motion, np.linspace(0.5 + 1e-9, 1.0, 101))
    assert cond > 2e-3
    check = ps.check_along(design, motion_loads(design, check_times(motion, 100), motion=motion), 10.0)
    assert check.all_feasible and check.min_tension >= 10.0 - 1e-5 and check.best_floor_min >= 10.0


def test_physical_preset_tracks_with_no_cable_slack(design):
    """The `physical` preset (tension-only cables, the CTC's QP over every cable with t >= t_min, IFF on
    cables 7-12 with the sensor and stroke limits) over the whole trajectory: it tracks the reference and
    no cable goes slack; the allocation never misses its bounds."""
    from dataclasses import replace

    from diagrams.experiments.run import run
    from diagrams.station import build_station, load_scenario
    s = load_scenario("physical")
    assert s.structure == "manipulator-prestressed" and not s.bilateral and s.ctc.t_min >= 5.0
    r = run(build_station(replace(s, duration=1.5)), progress=False)
    sm = r.summary
    assert sm["sim_time_s"] == pytest.approx(1.5)
    assert sm["max_tracking_error_m"] < 1e-3 and sm["max_tracking_error_deg"] < 0.1
    assert sm["ctc"]["allocation_misses"] == 0
    assert sm["min_tension_N"] > 1.0        # every cable taut at every logged sample
    assert np.min(r.series["tensions"]) > 1.0


def test_cli_fold_check_passes_the_preset_amplitude(capsys):
    """`tensdrake prestress --amplitude 0.03` (the preset's motion): the conditioning check finds no fold
    and the margin there is above the minimum (the full command's fold: tests/test_prestress.py)."""
    from tensdrake.cli import main
    common = ["prestress", "manipulator", "--samples", "3", "--check-samples", "5", "--json"]
    assert main(common + ["--amplitude", "0.03", "--fold-samples", "101"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["fold_feasible"] and d["holds_motion"] and d["fold_margin_N"] >= 10.0
    assert main(["prestress", "manipulator", "--amplitude", "0"]) == 2
    assert "--amplitude" in capsys.readouterr().err


def test_tune_at_the_model_prestress(capsys):
    """`tensdrake tune --hold model`: the IFF gain of manipulator-prestressed at its home held by its own
    rest lengths (tension-only prestress; the linearisation checks they hold it); stable with margin. The
    thesis model has no rest lengths of its own: one line, exit 2."""
    from tensdrake.cli import main
    assert main(["tune", "manipulator-prestressed", "--plant", "pa2", "--hold", "model", "--with-highpass",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["hold"] == "model" and d["feasible"] and d["stable_at_all_operating_points"]
    assert d["gains"][0] > 0 and d["upward_gain_margin"] >= 2.0 and d["hinf_closed_dB"] < d["hinf_open_dB"]
    assert main(["tune", "manipulator", "--hold", "model"]) == 2
    err = capsys.readouterr().err
    assert "no rest length" in err and len(err.strip().splitlines()) == 1
