"""`tensdrake statics`: JSON figures for the catalog structures, the table, and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from tensdrake import catalog, statics
from tensdrake.cli import main

KEYS = ("dof", "self_stress_states", "mechanisms", "tensions_N", "min_tension_N", "compressive_cables",
        "method", "feasible", "residual")


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name,dof,s,m", [("planar", 1, 1, 0), ("s3-simplex", 12, 3, 0), ("tower", 18, 3, 0),
                                          ("manipulator", 18, 0, 0)])
def test_statics_json(capsys, name, dof, s, m):
    code, out, _ = run(capsys, "statics", name, "--json")
    assert code == 0
    d = json.loads(out)
    for k in KEYS:
        assert k in d
    assert (d["dof"], d["self_stress_states"], d["mechanisms"]) == (dof, s, m)
    # the numbers are the library's (same computation, through the command line)
    r = statics.inverse_statics(catalog.load(name))
    np.testing.assert_allclose(d["tensions_N"], r.tensions, atol=1e-12)
    assert d["compressive_cables"] == r.compressive_cables and d["feasible"] == r.feasible


def test_manipulator_json_names_pushing_cables(capsys):
    _, out, _ = run(capsys, "statics", "manipulator", "--json")
    d = json.loads(out)
    assert d["method"] == "least-squares" and d["feasible"] is False
    assert d["compressive_cables"] == [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18]
    assert d["min_tension_N"] < 0 and d["residual"] < 1e-10


def test_statics_table(capsys):
    code, out, _ = run(capsys, "statics", "manipulator")
    assert code == 0
    assert "C13" in out and "pushes" in out and "least-squares" in out


def test_bilateral_and_t_min_flags(capsys):
    _, out, _ = run(capsys, "statics", "s3-simplex", "--json", "--t-min", "10")
    d = json.loads(out)
    assert d["feasible"] is False and "4, 5, 11" in d["message"]


@pytest.mark.parametrize("argv,needle", [(["statics", "tower", "--pose", "up"], "--pose"),
                                         (["statics", "nope.yaml"], "nope.yaml"),
                                         (["statics", "tower-11"], "1..10")])
def test_bad_input_is_one_line_exit_2(argv, needle):
    r = subprocess.run([sys.executable, "-m", "tensdrake.cli", *argv], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and needle in r.stderr and "Traceback" not in r.stderr


def test_prestress_and_rest_length_figures(capsys):
    """S3 with cross-diagonals: no self-stress tensions cables 4, 5, 11 (the reference file: 'zero force
    in symmetric prestress'), and the author's rest lengths are an equilibrium: the diagonals carry
    (L - L0) k_s / L0 as the table implies, and nothing is left unbalanced."""
    assert main(["statics", "s3-simplex", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["prestressable"] is False and d["prestress_limiting_cables"] == [4, 5, 11]
    m = catalog.load("s3-simplex")
    expected = [max(0.0, c.specific_stiffness * (L - c.rest_length) / c.rest_length)
                for c, L in zip(m.cables, m.cable_lengths())]
    assert np.allclose(d["rest_length_tensions_N"], expected, rtol=1e-12, atol=1e-9)
    assert d["rest_length_imbalance"] < 1e-6 * max(expected)
    # the best prestress state and the rest lengths' tensions are the same pattern
    state = np.array(d["best_prestress_state"])
    assert np.allclose(state, np.array(expected) / max(expected), atol=1e-3)
    # the planar example is prestressable; the manipulator has no self-stress at all
    assert main(["statics", "planar", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["prestressable"] is True
    assert main(["statics", "manipulator", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["prestressable"] is False


def test_negative_t_min_is_refused(capsys):
    code, out, err = run(capsys, "statics", "manipulator", "--t-min", "-1")
    assert code == 2 and out == "" and err.count("\n") == 1 and "t_min = -1.0 N" in err and "bilateral cables" in err and "=True" not in err


def test_statics_text_labels_carry_units(capsys):
    _, out, _ = run(capsys, "statics", "s3-simplex")
    assert "tension [N]" in out and "(generalised force, N or N m)" in out


def test_without_gravity_the_table_is_the_prestress(capsys):
    """S3 (gravity off): inverse statics needs no tension, so the table shows what holds the structure: the
    model's rest lengths' tensions and the best self-stress state, not a column of zeros."""
    code, out, _ = run(capsys, "statics", "s3-simplex")
    assert code == 0 and "no load at this pose (gravity off)" in out and "prestress tension [N]" in out
    m = catalog.load("s3-simplex")
    t_rl, _ = statics.rest_length_tensions(m)
    row = next(line for line in out.splitlines() if line.strip().startswith("C2 "))
    assert float(row.split()[1]) == pytest.approx(t_rl[1], rel=1e-5) and t_rl[1] > 70
    code, out, _ = run(capsys, "statics", "s3-simplex", "--json")
    assert json.loads(out)["no_load"] is True
    # with a load (the manipulator under gravity) the table is the inverse-statics tensions
    code, out, _ = run(capsys, "statics", "manipulator")
    assert "no load" not in out and "tension [N]" in out


def test_bilateral_says_what_was_solved(capsys):
    code, out, _ = run(capsys, "statics", "manipulator", "--bilateral")
    line = out.splitlines()[1]
    assert code == 0 and "with bilateral cables (--bilateral: cables may push)" in line
    assert "the unique tensions" in line and "the pose is held" in line and "NOT feasible" not in line
    code, out, _ = run(capsys, "statics", "manipulator")
    assert "with tension-only cables" in out.splitlines()[1] and "NOT feasible" in out.splitlines()[1]
