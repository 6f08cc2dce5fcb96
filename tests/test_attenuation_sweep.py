"""Table 20's runs end to end on the thesis station: `tensdrake experiment attenuation --scheduler ADDRESS`
on a local dask.distributed cluster (the sweep's dask path), short runs (0.15 s, the noise from its onset 0.1 s),
two seeds; the folder it writes; nothing written when the experiment cannot run."""

import json

import numpy as np
import pytest

from tensdrake.diagrams.scenario import load_scenario

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

distributed = pytest.importorskip("distributed")

from tensdrake.cli import main  # noqa: E402
from tensdrake.diagrams.experiments import attenuation as at  # noqa: E402


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("att") / "noise"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        code = main(["experiment", "attenuation", "--disturbance", "noise", "--gain", "35", "--seeds", "2",
                     "--duration", "0.15", "--window", "onset", "--scheduler", cluster.scheduler_address, "--out", str(out), "--json"])
    assert code == 0
    return out


@pytest.mark.slow
def test_the_folder_holds_table20_its_runs_and_plots(cli_run, capsys):
    d = json.loads((cli_run / "attenuation.json").read_text())
    table = d["attenuation_percent"]
    assert set(table) == {"x", "y", "z"} and set(table["x"]) == {"u", "u_dot", "phi", "phi_dot", "spread"}
    assert all(np.isfinite(table[a][w]) and table[a][w] <= 100.0 for a in "xyz" for w in at.SIGNALS)
    # the mean and the spread are those of the per-seed tables (two seeds: two different realisations)
    per = d["per_seed_percent"]
    assert len(per) == 2 and per[0]["x"]["u"] != per[1]["x"]["u"]
    assert table["y"]["u"] == pytest.approx(np.mean([p["y"]["u"] for p in per]))
    assert table["y"]["spread"]["u"] == pytest.approx(np.std([p["y"]["u"] for p in per], ddof=1))
    assert d["gains_m_per_s"] == [35.0] and d["window_from_s"] == pytest.approx(0.1)
    assert d["thesis_percent"]["x"]["u"] == 88.6
    # the scenario of each of the six runs, loadable, and the plots
    assert len(d["scenarios"]) == 6
    s = load_scenario(str(cli_run / d["scenarios"][-1]))
    assert s.controller == "ctc+iff" and s.top_wrench.noise.seed == 23341 + 1 and s.loop.gains == [35.0]
    assert {"deviation_noise_thesis.png", "cable_forces_noise_thesis.png", "iff_power_noise_thesis.png"} <= set(d["plots"])
    assert all((cli_run / p).stat().st_size > 10_000 for p in d["plots"])
    assert not [p for p in cli_run.parent.iterdir() if "staging" in p.name]


@pytest.mark.slow
def test_the_runs_measure_the_disturbance_alone(cli_run):
    """Before the noise's onset the disturbed runs are the undisturbed ones (same build, same sensor
    seed); the IFF takes energy out of the structure (eq. 8.6, > 0 here) and the mid cables fluctuate
    less with it."""
    z = np.load(cli_run / "timeseries.npz")
    d = json.loads((cli_run / "attenuation.json").read_text())
    ref, dist = d["runs"][0], d["runs"][2]
    t = z[f"{ref}.t"]
    before = t < 0.1
    assert np.max(np.abs(z[f"{dist}.u"][before] - z[f"{ref}.u"][before])) < 1e-12
    assert np.max(np.abs(z[f"{dist}.u"][~before] - z[f"{ref}.u"][~before])) > 1e-7
    assert all(e > 0 for e in d["iff_energy_J"])
    f = d["mid_cable_force_fluctuation"]["per_seed"][0]
    assert sum(f["closed_rms_N"]) < sum(f["open_rms_N"])


def test_a_pulse_run_that_ends_before_the_falling_edge_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["experiment", "attenuation", "--disturbance", "pulse", "--duration", "0.5", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "falling edge" in err and "Traceback" not in err and not out.exists()
