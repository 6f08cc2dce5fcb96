"""`tensdrake info` / `tensdrake list`: JSON keys and errors."""

import json
import subprocess
import sys

import pytest

from tensdrake.cli import main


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
    code, out, _ = run(capsys, "list", "--json")
    assert code == 0 and {"planar", "s3-simplex", "tower", "manipulator"} <= set(json.loads(out)["structures"])


def test_bad_structure_is_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "tensdrake.cli", "info", "nope.yaml"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "nope.yaml" in r.stderr and "Traceback" not in r.stderr
