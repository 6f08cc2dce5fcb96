"""The documentation: the README stays short and its links resolve, and the site builds without a warning.

The site build (Sphinx, ``-W --keep-going``) executes every notebook in the shortened mode
(``TENSDRAKE_TEST=1``, as ``make docs``), so this is also the suite's notebook run: a cell that raises
fails the build, and each rendered notebook must show at least one figure. It fails on a docstring or
page that does not render, a cross-reference or local link that points nowhere, and a stale generated
page. External links are not fetched.
"""

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tensdrake.diagrams.scenario import Scenario

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))


def test_readme_is_short():
    lines = README.read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines: move the detail into a docs/ page"


def test_readme_links_resolve():
    text = README.read_text()
    anchors = {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
               for h in re.findall(r"^#+ (.*)$", text, re.M)}
    for link in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", link):
            continue
        path, _, anchor = link.partition("#")
        if path:
            assert (ROOT / path).exists(), f"README links to {link}, which does not exist"
        elif anchor:
            assert anchor in anchors, f"README links to #{anchor}, which is no heading"


def test_every_notebook_is_on_the_notebooks_page():
    page = (ROOT / "docs" / "notebooks.md").read_text()
    for name in NOTEBOOKS:
        assert f"notebooks/{name}\n" in page, f"docs/notebooks.md does not list {name}"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = {k: v for k, v in os.environ.items() if k != "TENSDRAKE_FULL_NOTEBOOKS"}
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q", "-j", "auto",
                           "-d", str(out / "doctrees"), str(ROOT / "docs"), str(out / "html")],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=3000)
    return proc, out / "html"


def test_site_builds_without_a_warning(site):
    proc, html = site
    assert proc.returncode == 0, f"sphinx-build failed:\n{proc.stderr[-6000:]}"
    assert (html / "index.html").exists()


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_rendered_with_figures(site, name):
    proc, html = site
    page = html / "notebooks" / f"{name}.html"
    assert page.exists(), f"{name} was not rendered:\n{proc.stderr[-3000:]}"
    text = page.read_text()
    assert "<img" in text, f"{name}: no figure in the rendered notebook"
    assert "output error" not in text and "Traceback (most recent call last)" not in text, f"{name} shows an error"


def test_scenario_reference_lists_every_key(site):
    _, html = site
    text = (html / "guide" / "scenarios.html").read_text()
    for f in dataclasses.fields(Scenario):
        assert f">{f.name}" in text or f">{f.name}." in text, f"scenario key {f.name} missing from the reference"
