"""Table 20's runs as a sweep on a local dask.distributed cluster (the path of --scheduler ADDRESS), end
to end on the thesis station: short runs (0.15 s, the noise starts at 0.1 s), one seed."""

import json

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from diagrams.experiments import attenuation as at  # noqa: E402


@pytest.mark.slow
def test_attenuation_sweep_on_a_local_dask_cluster(tmp_path):
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        r = at.experiment("noise", "thesis", gain=70.0, seeds=1, duration=0.15, scheduler=cluster.scheduler_address,
                          progress=False)
    assert [x["case"].controller for x in r["runs"]] == ["ctc", "ctc+iff", "ctc", "ctc+iff"]
    table = r["attenuation_percent"]
    assert set(table) == {"x", "y", "z"} and set(table["x"]) == {"u", "u_dot", "phi", "phi_dot", "spread"}
    assert all(np.isfinite(table[a][w]) and table[a][w] <= 100.0 for a in "xyz" for w in at.SIGNALS)
    # the undisturbed runs are the same motion: the deviations start at zero before the noise
    o, ref = r["runs"][2], r["runs"][0]
    before = r["runs"][0]["t"] < 0.1
    assert np.max(np.abs(o["signals"]["u"][before] - ref["signals"]["u"][before])) < 1e-12
    # the IFF takes energy out of the structure over the run (eq. 8.6 with this package's sign)
    assert r["iff_energy_J"][0] > 0
    s = at.write(r, tmp_path, plots_too=False)
    d = json.loads((tmp_path / "attenuation.json").read_text())
    assert d["attenuation_percent"] == s["attenuation_percent"] and len(list((tmp_path / "scenarios").glob("*.yaml"))) == 4
