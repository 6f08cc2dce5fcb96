"""`tensdrake modes manipulator --time T`: modes at operating points along the ch. 8 trajectory."""

import json

import numpy as np
import pytest

from tensdrake.cli import main


def modes(capsys, *extra):
    assert main(["modes", "manipulator", "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_start_of_the_trajectory_is_the_home_pose(capsys):
    home = modes(capsys)
    t0 = modes(capsys, "--time", "0.5", "--hold", "statics")
    # two routes to the same linearisation: static solve + Linearize vs inverse statics at the snapshot
    assert np.allclose(t0["frequencies_Hz"], home["frequencies_Hz"], rtol=1e-6)
    assert np.allclose(t0["damping_ratios"], home["damping_ratios"], rtol=1e-5, atol=1e-8)


def test_half_cycle_softens_the_structure(capsys):
    """At T/2 the manipulator is bent and its first mode drops to ~15 Hz: the start of the thesis's
    resonant band (ch. 8.1: 15 Hz to 2 kHz); at home it is 42.5 Hz."""
    d = modes(capsys, "--time", "1.0")
    assert d["hold"] == "dynamics" and d["excluded_modes"] == 0 and len(d["frequencies_Hz"]) == 18
    assert d["frequencies_Hz"][0] == pytest.approx(15.4, abs=0.5)
    assert d["frequencies_Hz"][-1] < 2000.0
    assert d["compressive_cables"]  # the thesis design pushes along the way, too


def test_time_needs_a_trajectory_structure(capsys):
    assert main(["modes", "tower", "--time", "1.0"]) == 2
    assert "does not have the joint tree" in capsys.readouterr().err   # the ch. 8 motion needs its coordinates
    assert main(["modes", "manipulator", "--time", "-1"]) == 2
    assert main(["modes", "s3-simplex", "--model", "fem", "--time", "1"]) == 2
    assert main(["modes", "manipulator", "--hold", "statics"]) == 2
    assert "give its time too" in capsys.readouterr().err
    assert main(["modes", "manipulator", "--time", "1", "--bilateral"]) == 2
