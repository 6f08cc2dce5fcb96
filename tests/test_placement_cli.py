"""`tensdrake place`: JSON records, figures, and one-line errors."""

import json

import pytest

from tensdrake.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_sensitivity_on_the_thesis_table(capsys):
    code, out, _ = run(capsys, "place", "s3-simplex", "--criterion", "sensitivity", "--n", "3", "--table", "thesis",
                       "--json")
    d = json.loads(out)
    assert code == 0
    assert d["cables"] == ["C2", "C7", "C10"] and d["cable_numbers"] == [2, 7, 10]   # Fig. 38: the diagonals
    assert d["proven_optimal"] and d["objective"] > 0 and d["solve_s"] >= 0
    assert d["table"].startswith("thesis")


def test_every_n_is_a_list_of_records_and_the_curve_rises(capsys, tmp_path):
    fig = tmp_path / "s.png"
    code, out, _ = run(capsys, "place", "s3-simplex", "--criterion", "sensitivity", "--n", "all", "--table", "thesis",
                       "--json", "--plot", str(fig))
    recs = json.loads(out)
    assert code == 0 and [r["n"] for r in recs] == list(range(1, 13))
    S = [r["objective"] for r in recs]
    assert S[0] == 0 and all(b >= a for a, b in zip(S, S[1:]))   # Fig. 37: monotone, one cable moves nothing both ways
    assert fig.stat().st_size > 10_000


def test_tower_degc_one_operating_point(capsys, tmp_path):
    fig = tmp_path / "t.png"
    code, out, _ = run(capsys, "place", "tower", "--criterion", "degc", "--n", "3", "--ops", "1", "--json",
                       "--plot", str(fig))
    d = json.loads(out)
    assert code == 0 and len(d["cables"]) == 3 and d["proven_optimal"]
    assert 0 < d["objective"] <= 1
    assert d["least_mode"]["index"] in d["modes"] and d["least_mode"]["frequency_Hz"] > 0
    assert d["spiral_fractions"] == [0.0] and d["op1_distance_from_published_m"] > 0.01
    assert fig.stat().st_size > 10_000


def test_text_output_and_ga(capsys):
    code, out, _ = run(capsys, "place", "tower", "--criterion", "dego", "--n", "2", "--ops", "0", "--solver", "ga",
                       "--per-mode")
    assert code == 0 and "n =   2" in out and "not proven" in out


@pytest.mark.parametrize("argv,msg", [
    (["tower", "--criterion", "degc", "--n", "16", "--ops", "0"], "has 15 cables"),
    (["tower", "--criterion", "degc", "--n", "x"], "--n must be"),
    (["planar", "--criterion", "degc", "--n", "1", "--ops", "3"], "tower only"),
    (["tower", "--criterion", "sensitivity", "--n", "2"], "S3 simplex"),
    (["s3-simplex", "--criterion", "sensitivity", "--n", "2", "--ops", "2"], "vibration criteria"),
    (["s3-simplex", "--criterion", "sensitivity", "--n", "2", "--table", "/nonexistent.csv"], "does not exist"),
    (["tower", "--criterion", "degc", "--n", "2", "--ops", "0", "--time-limit", "-1"], "time limit must be positive"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, msg):
    code, out, err = run(capsys, "place", *argv)
    assert code == 2 and msg in err and err.count("\n") == 1 and out == ""


def test_sizes_through_the_sweep_runner_give_the_same_records(capsys):
    """--workers sends each n to the sweep runner's process pool: same answers as the serial run."""
    argv = ["place", "tower", "--criterion", "dego", "--n", "all", "--ops", "0", "--json"]
    code, out, _ = run(capsys, *argv)
    code2, out2, _ = run(capsys, *argv, "--workers", "2")
    strip = lambda recs: [(r["n"], r["cables"], round(r["objective"], 12)) for r in json.loads(recs)]
    assert code == code2 == 0 and strip(out) == strip(out2)
