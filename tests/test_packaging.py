"""The install layout: systems/ and diagrams/ are folders at the top of the repository that install as
tensdrake.systems and tensdrake.diagrams (pyproject's package-dir), so every package must be listed and
no module may import the bare top-level names (they exist only in a source checkout)."""

import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"tensdrake": "tensdrake", "tensdrake.systems": "systems", "tensdrake.diagrams": "diagrams"}


def _packages_on_disk() -> set[str]:
    found = set()
    for name, folder in FOLDERS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            found.add(".".join((name, *rel)))
    return found


def test_every_package_is_listed_in_pyproject():
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert setup["package-dir"] == FOLDERS
    assert set(setup["packages"]) == _packages_on_disk()


def test_no_module_imports_the_bare_folder_names():
    bare = re.compile(r"^\s*(from|import) (systems|diagrams)\b", re.M)
    offenders = [str(p.relative_to(ROOT)) for folder in ("tensdrake", "systems", "diagrams", "tests", "benchmarks")
                 for p in (ROOT / folder).rglob("*.py") if bare.search(p.read_text())]
    assert offenders == []


@pytest.mark.slow
def test_the_wheel_holds_the_namespaced_packages(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                    str(tmp_path), str(ROOT)], check=True, capture_output=True)
    wheel = next(tmp_path.glob("tensdrake-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for module in ("tensdrake/systems/cables.py", "tensdrake/diagrams/station.py",
                   "tensdrake/diagrams/experiments/run.py", "tensdrake/data/scenarios/thesis.yaml"):
        assert module in names
    assert not any(n.startswith(("systems/", "diagrams/")) for n in names)
