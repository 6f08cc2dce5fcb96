"""Data a user reads back: every logged array carries its column labels and unit, in RunResult and in
timeseries.npz, and the labels are right (checked against a second path to the same quantity)."""

import json
from dataclasses import replace

import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.cli import main
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import load_scenario, with_disturbance
from tensdrake.diagrams.station import build_station


@pytest.fixture(scope="module")
def result():
    s = with_disturbance(load_scenario("thesis"), "pulse")
    s = replace(s, duration=0.02, top_wrench=replace(s.top_wrench, pulse=replace(s.top_wrench.pulse, start=0.005)))
    return run(build_station(s), progress=False)


def test_every_series_has_a_label_per_column_and_a_unit(result):
    assert set(result.names) == set(result.series) == set(result.units)
    for key, x in result.series.items():
        assert len(result.names[key]) == x.shape[1], key
        u = result.units[key]
        assert isinstance(u, str) or len(u) == x.shape[1], key
    assert result.names["tensions"] == [f"C{k}" for k in range(1, 19)] and result.units["tensions"] == "N"
    assert result.names["sensed_tensions"] == [f"C{k}" for k in range(7, 13)]
    assert result.units["power"] == "W" and result.units["strokes"] == "m"
    assert result.names["top_wrench"] == ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
    assert result.units["q"][:6] == ["rad"] * 3 + ["m"] * 3 and result.names["q"] == result.q_names


def test_the_labels_name_the_right_columns(result):
    # the platform's pose and velocity come out of the plant by their own selectors: the same numbers
    # must sit under the same labels in q and v
    for a in ("roll", "pitch", "yaw", "x", "y", "z"):
        assert np.array_equal(result.column("q", f"top.{a}"), result.column("platform_pose", f"top.{a}"))
    for a in ("wx", "wy", "wz", "vx", "vy", "vz"):
        assert np.array_equal(result.column("v", f"top.{a}"), result.column("platform_velocity", f"top.{a}"))
    # the pulse pushes along +x (148 N) from 5 ms on, and nothing else
    fx = result.column("top_wrench", "Fx")
    assert fx.max() > 100 and np.all(result.column("top_wrench", "Fy") == 0)
    with pytest.raises(KeyError, match="C19"):
        result.column("tensions", "C19")


def test_timeseries_npz_carries_names_and_units(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["simulate", "manipulator", "--preset", "thesis", "--duration", "0.01", "--no-progress",
                 "--out", str(out)]) == 0
    d = np.load(out / "timeseries.npz")
    arrays = [k for k in d.files if "." not in k and k not in ("t", "q_names")]
    assert {"q", "v", "tensions", "sensed_tensions", "power"} <= set(arrays)
    for k in arrays:
        assert len(d[f"{k}.names"]) == d[k].shape[1] and f"{k}.unit" in d.files, k
    assert str(d["t.unit"]) == "s" and str(d["tensions.unit"]) == "N"
    assert list(d["sensed_tensions.names"]) == [f"C{k}" for k in range(7, 13)]
    # the passive run's file too
    assert main(["simulate", "planar", "--duration", "0.01", "--out", str(tmp_path / "p")]) == 0
    p = np.load(tmp_path / "p" / "timeseries.npz")
    m = catalog.load("planar")
    assert list(p["tensions.names"]) == [c.name for c in m.cables] and str(p["lengths.unit"]) == "m"
    assert len(p["q.names"]) == p["q"].shape[1] == m.dof
    json.loads((tmp_path / "p" / "summary.json").read_text())
