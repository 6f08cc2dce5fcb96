"""The two entry points of a fresh clone: `make demo` needs no browser and installs none; `make test` says
that it installs one before it does, and NO_BROWSER=1 skips it (dry runs: nothing is installed here)."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _dry(*targets, env=None) -> str:
    # -W: as if pyproject.toml had changed, so the install steps are printed too; PATH without chromium
    e = {**os.environ, "PATH": "/usr/bin:/bin", **(env or {})}
    return subprocess.run(["make", "-n", "-W", "pyproject.toml", *targets], cwd=ROOT, capture_output=True,
                          text=True, env=e, check=True).stdout


def test_make_demo_installs_no_browser():
    out = _dry("demo")
    assert "apt-get" not in out and "tensdrake demo" in out
    assert out.index("creating .venv") < out.index("pip install")        # said before the install starts


def test_make_test_says_it_installs_the_browser_first_and_can_skip_it():
    out = _dry("test")
    assert out.index("installing Debian's chromium") < out.index("apt-get install")
    assert "NO_BROWSER=1" in out
    # NO_BROWSER=1: the browser step is a no-op before it looks for chromium or apt-get (run for real)
    r = subprocess.run([shutil.which("make"), "--no-print-directory", "browser", "NO_BROWSER=1"], cwd=ROOT, capture_output=True,
                       text=True, env={"PATH": "/nonexistent"}, check=False)
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
