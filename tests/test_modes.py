"""Modes from Drake's linearisation of plant + cables, and the eigen-analysis helper."""

import json
import math

import numpy as np
import pytest
import yaml

from tensdrake import catalog, statics
from tensdrake.cli import main
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.modes import modal_analysis, multibody_modes
from tensdrake.fem import fem_modes
from tensdrake.model import ModelError

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def test_modal_analysis_of_a_known_system():
    # Independent truth: a hand-built 3-dof system. dof 1-2: M = diag(2, 1), K = [[300, -100],
    # [-100, 100]], C = 0.01 K (proportional, so the modes are K-M modes with zeta = 0.01 omega / 2);
    # dof 3: a free coordinate with damping (lambda = 0 and -c/m): excluded.
    M = np.diag([2.0, 1.0, 1.0])
    K = np.array([[300.0, -100, 0], [-100, 100, 0], [0, 0, 0]])
    C = 0.01 * K + np.diag([0, 0, 5.0])
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ K, -Mi @ C]])
    res = modal_analysis(A, 3)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M[:2, :2], K[:2, :2])).real)
    w = np.sqrt(w2)
    assert res.excluded_modes == 1 and len(res.frequencies_Hz) == 2
    assert np.allclose(res.frequencies_Hz, w / (2 * np.pi), rtol=1e-12)
    assert np.allclose(res.damping_ratios, 0.01 * w / 2, rtol=1e-12)


def test_modal_analysis_overdamped_and_bad_shape():
    # x'' + 10 x' + 9 x = 0: lambda = -1, -9, omega = 3, zeta = 10 / 6
    res = modal_analysis(np.array([[0.0, 1.0], [-9.0, -10.0]]), 1)
    assert res.frequencies_Hz[0] == pytest.approx(3 / (2 * np.pi), rel=1e-12)
    assert res.damping_ratios[0] == pytest.approx(10 / 6, rel=1e-12)
    with pytest.raises(ModelError, match="square"):
        modal_analysis(np.zeros((2, 3)))
    with pytest.raises(ModelError, match="degrees of freedom"):
        modal_analysis(np.zeros((4, 4)), 3)


def test_planar_mode_is_the_analytic_pendulum_with_cables():
    """Appendix-A planar structure: a strut of length a pinned at the origin, tip cables to (+-a, 0).
    With theta the strut angle, L1 = a sqrt(2 (1 - sin theta)), L2 = a sqrt(2 (1 + sin theta)), so at
    theta = 0: L' = -+a / sqrt(2), L'' = -a sqrt(2) / 4 for both. Cable stiffness k = k_s / L0, tension
    T = k (L - L0), damping c = b_s / L0:
        K = sum k L'^2 + T L'' = k a^2 - T a / sqrt(2),   C = c a^2,
        I = m (3 r^2 + a^2) / 12 + m a^2 / 4   (solid cylinder about the pin),
        omega = sqrt(K / I),  zeta = C / (2 sqrt(K I)).
    Linearisation is exact up to round-off: rtol 1e-9."""
    m = catalog.load("planar")
    a = 1.0
    cab = m.cables[0]
    L0 = cab.rest_length
    k = cab.specific_stiffness / L0
    T = k * (math.sqrt(2) * a - L0)
    K = k * a ** 2 - T * a / math.sqrt(2)
    s = m.struts[0]
    mass = m.strut_mass(s)
    I = mass * (3 * (s.diameter / 2) ** 2 + a ** 2) / 12 + mass * a ** 2 / 4
    C = cab.specific_damping / L0 * a ** 2
    res, eq = multibody_modes(m)
    assert res.frequencies_Hz.shape == (1,) and res.excluded_modes == 0
    assert res.frequencies_Hz[0] == pytest.approx(math.sqrt(K / I) / (2 * math.pi), rel=1e-9)
    assert res.damping_ratios[0] == pytest.approx(C / (2 * math.sqrt(K * I)), rel=1e-9)


def test_s3_modes_positive_sorted_and_counted():
    m = catalog.load("s3-simplex")
    res, eq = multibody_modes(m)
    f = res.frequencies_Hz
    assert np.all(f > 0) and np.all(np.diff(f) >= 0)
    assert len(f) + res.excluded_modes == m.dof  # 2 dof eigenvalues, two per mode
    # the excluded ones are the struts spinning about their own axes: statics counts them as trivial
    assert res.excluded_modes == statics.analyse(m).n_trivial == 3
    assert np.all((res.damping_ratios >= 0) & (res.damping_ratios < 1))
    # the softest mode is the prestress-stiffened mechanism: its cables stretch only to second order,
    # so they cannot damp it (docs/design.md)
    assert res.damping_ratios[0] < 1e-6 < res.damping_ratios[1]


def test_manipulator_modes_at_home():
    m = catalog.load("manipulator")
    op = home_rest_lengths(m)
    res, eq = multibody_modes(m, rest_lengths=op.rest_lengths, bilateral=op.bilateral)
    assert len(res.frequencies_Hz) == 18 and res.excluded_modes == 0  # no trivial direction (U-joints)
    assert np.all(res.frequencies_Hz > 0) and np.all(np.diff(res.frequencies_Hz) >= 0)
    # within the thesis's resonant band "15 Hz to 2 kHz" (ch. 8.2)
    assert 15 < res.frequencies_Hz[0] and res.frequencies_Hz[-1] < 2000


def test_modes_cli(capsys):
    assert main(["modes", "s3-simplex", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("frequencies_Hz", "damping_ratios", "excluded_modes", "pose", "cables", "bilateral"):
        assert key in d
    assert d["pose"] == "home" and d["cables"] == "tension-only" and len(d["frequencies_Hz"]) == 9
    assert main(["modes", "manipulator", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["bilateral"] is True and "inverse statics" in d["note"]
    assert main(["modes", "planar"]) == 0  # the text form: one line per mode
    text = capsys.readouterr().out
    assert "1 modes" in text and "Hz" in text


def test_modes_cli_fem(capsys):
    assert main(["modes", "planar", "--model", "fem", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["model"] == "fem"
    assert np.allclose(d["frequencies_Hz"], fem_modes(catalog.load("planar"))["frequencies_Hz"])


def test_modes_cli_bad_input(capsys):
    assert main(["modes", "s3-simplex", "--pose", "sideways"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pose must be one of home" in err[0]
    assert main(["modes", "no-such-structure"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_modes_say_when_the_pose_is_not_an_equilibrium(capsys):
    """The tower's published geometry is not an equilibrium with its 0.9 x length rest lengths: the
    modes are those of the equilibrium found from it, and the output says how far away that is."""
    assert main(["modes", "tower", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["equilibrium_node_offset_m"] > 1e-2 and "not an equilibrium" in d["note"]
    assert main(["modes", "s3-simplex", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["equilibrium_node_offset_m"] < 1e-12 and "not an equilibrium" not in d["note"]


def _modes(capsys, *argv):
    assert main(["modes", *argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert main(["modes", *argv]) == 0
    return d, capsys.readouterr().out


def _table_rows(text):
    """(mode, frequency, zeta) of the frequency column."""
    rows = []
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].isdigit():
            rows.append((int(parts[0]), float(parts[1]), float(parts[2])))
    return rows


def test_overdamped_modes_are_not_in_the_frequency_column(capsys):
    """The tower's multibody modes from the 4th on have zeta >= 1: they do not oscillate. They are listed apart with
    their two decay rates, whose product is omega^2 and whose sum is 2 zeta omega."""
    d, text = _modes(capsys, "tower")
    z, f = np.array(d["damping_ratios"]), np.array(d["frequencies_Hz"])
    assert d["overdamped_modes"] == [i + 1 for i in np.flatnonzero(z >= 1)] and len(d["overdamped_modes"]) >= 3
    rows = _table_rows(text)
    assert rows and all(zeta < 1 for _, _, zeta in rows)
    assert {m for m, _, _ in rows}.isdisjoint(d["overdamped_modes"])
    for m, (a, b) in zip(d["overdamped_modes"], d["overdamped_decay_rates_1_s"]):
        w = 2 * np.pi * f[m - 1]
        assert a * b == pytest.approx(w * w, rel=1e-9) and a + b == pytest.approx(2 * z[m - 1] * w, rel=1e-9)
        assert f"{m:4d}  decay rates" in text
    # how many depends on which of the tension-only tower's equilibria the static solve lands on (its
    # slack cables leave a mechanism; round-off moves the landing point), so the header is held to the data
    assert f"+ {len(d['overdamped_modes'])} overdamped" in text.splitlines()[0]


def test_modes_say_which_cables_are_slack_and_which_model(capsys):
    """S3: 11 Hz (zeta 0) multibody vs 149 Hz FEM. The output says why: the multibody equilibrium has the
    cross-diagonals 4, 5, 11 slack (the 11 Hz mode is held by prestress alone, undamped), while the FEM
    counts them taut at zero tension with their full axial stiffness; each says its mass/stiffness model."""
    mb, text = _modes(capsys, "s3-simplex")
    assert mb["slack_cables"] == [4, 5, 11] and "slack cables at that equilibrium" in text and ": 4, 5, 11" in text
    assert "model: multibody: Drake Linearize" in text and "massless cables" in text
    assert mb["frequencies_Hz"][0] == pytest.approx(10.99, abs=0.05) and mb["damping_ratios"][0] < 1e-6
    fem, text = _modes(capsys, "s3-simplex", "--model", "fem")
    assert fem["slack_cables"] == [] and fem["zero_tension_taut_cables"] == [4, 5, 11]
    assert "taut at zero tension (full axial stiffness): 4, 5, 11" in text
    assert "model: FEM" in text and "consistent mass" in text and fem["frequencies_Hz"][0] > 100
    # with every cable taut (--bilateral) the two models agree on the first mode: 148.9 vs 149.0 Hz (they
    # still differ in mass: rigid cylinders vs consistent bars, and the FEM's elastic struts; 0.2 %)
    bi, _ = _modes(capsys, "s3-simplex", "--bilateral")
    assert bi["frequencies_Hz"][0] == pytest.approx(fem["frequencies_Hz"][0], rel=2e-3)
    # the tower: the multibody modes belong to another equilibrium, with 9 cables slack there
    tw, text = _modes(capsys, "tower")
    assert "configuration: another equilibrium" in text and len(tw["slack_cables"]) == 9


def test_fem_fills_missing_rest_lengths_as_the_multibody_path(capsys, tmp_path):
    """A structure without rest lengths (here the S3 simplex under gravity, its rest lengths removed) gets
    them from inverse statics for the FEM too, as for the multibody modes, and says so."""
    d = catalog.load("s3-simplex").to_dict()
    d["gravity"] = [0.0, 0.0, -9.81]
    for c in d["cables"]:
        del c["rest_length"]
    p = tmp_path / "s3_no_rest_lengths.yaml"
    p.write_text(yaml.safe_dump(d))
    out, _ = _modes(capsys, str(p), "--model", "fem")
    assert out["rest_lengths"] == "inverse statics at the model configuration" and "inverse statics" in out["note"]
    m = catalog.load(str(p))
    op = home_rest_lengths(m)
    ref = fem_modes(m.with_rest_lengths(op.rest_lengths), bilateral=op.bilateral)
    assert np.allclose(out["frequencies_Hz"], ref["frequencies_Hz"], rtol=1e-12)
    # the manipulator's platforms are rigid bodies the nodal FEM does not have: say what to use instead
    assert main(["modes", "manipulator", "--model", "fem"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "use the multibody model" in err and "no rest length" not in err


def test_a_time_after_the_trajectory_says_the_pose_is_held(capsys):
    assert main(["trajectory", "manipulator", "--time", "1e9", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "after the motion ends (1.5 s): the end pose is held" in d["pose_held"]
    assert main(["trajectory", "manipulator", "--time", "0.2"]) == 0
    assert "before the motion starts (0.5 s): the start pose is held" in capsys.readouterr().out
    assert main(["trajectory", "manipulator", "--time", "1.0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pose_held"] is None
    assert main(["modes", "manipulator", "--time", "100", "--hold", "statics"]) == 0
    assert "note: t = 100 s is after the motion ends (1.5 s): the end pose is held" in capsys.readouterr().out
