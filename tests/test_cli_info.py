"""`tensdrake info` / `tensdrake list`: JSON keys and errors."""

import inspect
import json
import subprocess
import sys

import pytest

from tensdrake import catalog, generators
from tensdrake.cli import main
from tensdrake.model import ModelError


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name,dof", [("planar", 1), ("s3-simplex", 12), ("tower", 18), ("manipulator", 18)])
def test_info_json(capsys, name, dof):
    code, out, _ = run(capsys, "info", name, "--json")
    d = json.loads(out)
    assert code == 0
    for key in ("nodes", "struts", "cables", "platforms", "joints", "dof"):
        assert isinstance(d[key], int)
    assert d["dof"] == dof


def test_list(capsys):
    """Every name `list` gives works (the families' whole ranges are built in test_generators.py), and each
    entry says what it is, its parameters (with their meaning) and an example that loads."""
    code, out, _ = run(capsys, "list", "--json")
    d = json.loads(out)
    assert code == 0 and {"planar", "s3-simplex", "tower", "manipulator"} <= set(d["structures"])
    assert "tower-N" not in d["structures"]
    for fam, (lo, hi) in generators.FAMILY_STAGES.items():
        assert {f"{fam}-{n}" for n in range(lo, hi + 1)} <= set(d["structures"])
        assert f"{fam}-{lo - 1}" not in d["structures"] and f"{fam}-{hi + 1}" not in d["structures"]
    assert set(d["structures"]) == {n for e in d["entries"] for n in e["names"]}
    for e in d["entries"]:
        assert e["description"]
        if e["name"] in catalog.BUILDERS:
            signature = inspect.signature(catalog.BUILDERS[e["name"]]).parameters
            assert [p["name"] for p in e["parameters"]] == list(signature)
            assert all(p["meaning"] for p in e["parameters"])
        catalog.load(e["example"]) if "-N" not in e["name"] else None
    code, out, _ = run(capsys, "list")
    assert "tower-1 .. tower-10" in out and "manipulator-2 .. manipulator-10" in out
    assert "strut_force = 100.0: strut compression" in out and "e.g. tensdrake info planar:a=0.5" in out


def test_bool_builder_parameter():
    assert catalog.load("tower:top_plate=true") == catalog.load("tower-plate")
    assert catalog.load("tower:top_plate=0") == catalog.load("tower")
    with pytest.raises(ModelError, match="top_plate is true or false"):
        catalog.load("tower:top_plate=maybe")


@pytest.mark.parametrize("name,rows", [
    ("manipulator", {"cables": "18   12 spool, 6 piezo", "joints": "6   6 universal",
                     "welded": "1   lower (to the world)", "free bodies": "1   6 coordinates each"}),
    ("tower-plate", {"joints": "9   7 ball + 2 loop-closing ball",
                     "dof": "15   21 coordinates less 3 per loop-closing joint", "gravity": "off"}),
    ("tower-2", {"joints": "3   3 ball", "free bodies": "3   6 coordinates each"}),
])
def test_info_prints_a_table_a_person_reads(capsys, name, rows):
    code, out, _ = run(capsys, "info", name)
    assert code == 0 and "{" not in out and "'" not in out   # no Python reprs
    for key, value in rows.items():
        assert any(line.split() and line.strip().startswith(key) and value in line for line in out.splitlines()), \
            (key, out)


def test_bad_structure_is_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "tensdrake.cli", "info", "nope.yaml"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "nope.yaml" in r.stderr and "Traceback" not in r.stderr
