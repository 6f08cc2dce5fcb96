"""The disk cache of arrays shared by processes: computed once for a key, read back bit for bit, a new
entry for a new key, written whole under concurrent writers, off when asked or when it cannot write."""

import multiprocessing as mp
import os
import time

import numpy as np
import pytest

from tensdrake import cache, catalog
from tensdrake.diagrams import station

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def _slow(marker_dir: str, key: str):
    def compute():
        # one marker file per computation: the test counts how many processes computed
        open(os.path.join(marker_dir, f"{os.getpid()}-{time.perf_counter_ns()}"), "w").close()
        time.sleep(0.5)
        return {"x": np.arange(5.0) / 3.0, "y": np.array([[1.0, np.pi]])}
    return cache.arrays("test", key, compute)


def _worker(args):
    folder, marker_dir, key = args
    os.environ["TENSDRAKE_CACHE"] = folder
    return _slow(marker_dir, key)["x"].tolist()


def test_one_computation_for_a_key_and_bit_for_bit_reads(tmp_path, monkeypatch):
    monkeypatch.setenv("TENSDRAKE_CACHE", str(tmp_path / "c"))
    marks = tmp_path / "m"
    marks.mkdir()
    a = _slow(str(marks), "k1")
    b = _slow(str(marks), "k1")
    assert len(os.listdir(marks)) == 1                     # the second call read the file
    assert all(np.array_equal(a[k], b[k]) and a[k].dtype == b[k].dtype for k in a)
    _slow(str(marks), "k2")                                # another key: another computation
    assert len(os.listdir(marks)) == 2


def test_concurrent_processes_compute_once(tmp_path):
    """Four processes ask at once: the lock lets one compute, the others wait and read its file."""
    marks = tmp_path / "m"
    marks.mkdir()
    with mp.get_context("spawn").Pool(4) as pool:
        out = pool.map(_worker, [(str(tmp_path / "c"), str(marks), "shared")] * 4)
    assert len(os.listdir(marks)) == 1 and all(x == out[0] for x in out)
    assert not [f for f in os.listdir(tmp_path / "c") if f.startswith(".")]    # no temporary file left


@pytest.mark.parametrize("setting", ["off", "unwritable"])
def test_off_or_unwritable_computes_every_time(tmp_path, monkeypatch, setting):
    if setting == "unwritable":
        if os.geteuid() == 0:
            folder = "/proc/tensdrake-cache"        # nothing can be made there, not even by root
        else:
            folder = str(tmp_path / "ro")
            os.mkdir(folder, 0o500)
        monkeypatch.setenv("TENSDRAKE_CACHE", folder)
    else:
        monkeypatch.setenv("TENSDRAKE_CACHE", "off")
    marks = tmp_path / "m"
    marks.mkdir()
    _slow(str(marks), "k")
    _slow(str(marks), "k")
    assert len(os.listdir(marks)) == 2


def test_the_reference_tables_from_the_cache_are_the_computed_ones(tmp_path, monkeypatch):
    """The CTC's reference tables read back from disk give the same q, v, a as the ones just solved."""
    monkeypatch.setenv("TENSDRAKE_CACHE", str(tmp_path / "c"))
    model = catalog.load("manipulator")
    monkeypatch.setattr(station, "_TABLES", {})
    solved = station.reference_tables(model)
    assert len(list((tmp_path / "c").glob("reference-tables-*.npz"))) == 1
    monkeypatch.setattr(station, "_TABLES", {})            # a new process: only the disk remembers
    read = station.reference_tables(model)
    assert read is not solved
    for t in np.linspace(0.0, 2.0, 41):
        for f in ("q", "v", "a"):
            assert np.array_equal(getattr(solved, f)(*solved.window(t)), getattr(read, f)(*read.window(t)))
    assert np.array_equal(solved.q_before, read.q_before) and solved.segments == read.segments
