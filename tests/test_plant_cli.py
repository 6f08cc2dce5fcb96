"""`tensdrake plant`: the multi-OP plants P_a1 / P_a2 against the thesis's open-loop norms (ch. 8.1)."""

import json

import numpy as np
import pytest

from tensdrake.cli import main

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


@pytest.mark.parametrize("variant,thesis_db", [("pa1", 91.0), ("pa2", 14.6)])
def test_plant_norms_match_the_thesis(capsys, tmp_path, variant, thesis_db):
    out = tmp_path / f"{variant}.npz"
    code = main(["plant", "manipulator", "--plant", variant, "--out", str(out), "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    assert d["operating_times_s"] == [0.5, 0.75, 1.0, 1.25, 1.5]
    assert len(d["states_per_op"]) == 5
    # Thesis: H-inf(P_a1) = 91 dB, H-inf(P_a2) = 14.6 dB, linearised during the motion. Rebuilt from the
    # author's data (derived inertias, the files' filters), moving operating points give 91.08 / 14.60 dB;
    # the thesis quotes 2-3 digits, so we claim agreement within 0.3 dB.
    assert d["hold"] == "dynamics"
    assert d["hinf_dB"] == pytest.approx(thesis_db, abs=0.3)
    # The resonant band starts at 15 Hz (thesis: 15 Hz to 2 kHz): the P_a2 peak is the soft mode at T/2
    if variant == "pa2":
        assert 14.0 < d["peak_Hz"] < 17.0
    # no rigid or constraint-artefact modes in the prescribed-base model; T/2 is the softest pose
    assert d["excluded_modes_per_op"] == [0] * 5
    assert min(d["first_mode_Hz_per_op"]) == pytest.approx(d["first_mode_Hz_per_op"][2]) == pytest.approx(15.4, abs=0.3)
    z = np.load(out)
    assert z["A_0"].shape == (d["states_per_op"][0],) * 2
    assert list(z["input_names"]) == d["inputs"] and len(d["outputs"]) == 12
    assert list(z["times_s"]) == d["operating_times_s"]
    settings = json.loads(str(z["settings_json"]))   # the file says what produced it
    assert settings["plant"] == variant and settings["hold"] == "dynamics" and "drake" in settings["versions"]


def test_static_operating_points_are_close(capsys):
    """At rest (inverse statics) the plant differs from the moving one mostly at T/2 (14.06 vs 14.60 dB)."""
    assert main(["plant", "manipulator", "--plant", "pa2", "--hold", "statics", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["hold"] == "statics" and d["hinf_dB"] == pytest.approx(14.6, abs=1.0)


def test_plant_bad_input(capsys):
    assert main(["plant", "manipulator", "--times", "0.5,-1"]) == 2
    assert "operating times must be >= 0" in capsys.readouterr().err
    assert main(["plant", "tower"]) == 2
    assert "no platform on a free joint" in capsys.readouterr().err     # names the bodies to choose from (--body)
    assert main(["plant", "manipulator", "--out", "x.txt"]) == 2


def test_a_structure_the_thesis_never_had_gets_no_thesis_figure(capsys):
    assert main(["plant", "manipulator-prestressed", "--plant", "pa2", "--times", "1.0"]) == 0
    out = capsys.readouterr().out
    assert "H-inf (w -> z, open loop)" in out and "thesis" not in out
    assert main(["plant", "manipulator", "--plant", "pa2", "--times", "1.0,3", "--json"]) == 0
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert d["thesis_hinf_dB"] is None    # not Table 16's operating points
    # an operating time after the motion is its held end pose: said on stderr and in the JSON
    assert d["warnings"] == ["t = 3 s is after the motion ends (1.5 s): the end pose is held (at rest)"]
    assert err.strip().splitlines() == [f"tensdrake plant: warning: {d['warnings'][0]}"]
