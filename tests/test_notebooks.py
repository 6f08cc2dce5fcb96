"""The notebooks in notebooks/: committed clean, and (``make notebooks``) run top to bottom in full mode.

The suite's run in test mode (TENSDRAKE_TEST=1: shorter grids) is the documentation build
(tests/test_docs.py), which executes every notebook once and renders it; the full grids run here when
TENSDRAKE_FULL_NOTEBOOKS=1 (``make notebooks``, ``make test-latest``).

The kernel is ``python3`` with ``ipykernel`` installed in the same venv: jupyter_client replaces the
kernel spec's ``python`` with ``sys.executable``, so the notebooks import this checkout's packages and
no kernel has to be registered. The kernel inherits this process's environment, which is how the
test flag reaches it. A cell error fails the test with the notebook's name (parametrised by file).
"""

import os
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
EXPECTED = ["appendix_a_planar.ipynb", "ch3_iff_theory.ipynb", "ch6_s3_simplex.ipynb", "ch7_tower_fem.ipynb", "ch8_2_gain_tuning.ipynb",
            "ch8_3_nonlinear_runs.ipynb", "ch8_manipulator.ipynb", "faults_and_prestress.ipynb"]
# Per-cell limit: the slowest cell (ch. 8 plants + singular values) takes ~3 s in test mode on 2 cores;
# 120 s leaves room for a cold start (Drake import, numba cache) without hiding a hang.
CELL_TIMEOUT_S = 120


def test_every_chapter_has_its_notebook():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == EXPECTED


@pytest.mark.parametrize("name", EXPECTED)
def test_committed_notebook_is_clean(name):
    """Outputs are cleared in the repository and the test flag is read, so CI can shorten it."""
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code), f"{name}: clear the outputs"
    assert 'os.environ.get("TENSDRAKE_TEST") == "1"' in code[0].source, f"{name}: first cell must read the test flag"
    assert nb.cells[0].cell_type == "markdown" and "thesis" in nb.cells[0].source.lower()


# Full mode (the grids a reader runs): `make notebooks` and `make test-latest` set TENSDRAKE_FULL_NOTEBOOKS=1;
# the default suite runs the shortened mode once, in the documentation build (tests/test_docs.py).
FULL = os.environ.get("TENSDRAKE_FULL_NOTEBOOKS") == "1"


@pytest.mark.skipif(not FULL, reason="the shortened mode runs in the documentation build (tests/test_docs.py)")
@pytest.mark.parametrize("mode", ["full"])
@pytest.mark.parametrize("name", EXPECTED)
def test_notebook_runs(name, mode, monkeypatch):
    if mode == "test":
        monkeypatch.setenv("TENSDRAKE_TEST", "1")
    else:
        monkeypatch.delenv("TENSDRAKE_TEST", raising=False)
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = NotebookClient(nb, timeout=CELL_TIMEOUT_S * (1 if mode == "test" else 10), kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(NOTEBOOKS)}})
    client.execute()   # raises CellExecutionError naming the cell and the exception
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert images >= 1, f"{name}: no figure was drawn"


def test_kernel_is_this_interpreter():
    """The python3 kernel must be this venv's interpreter (else the notebooks would test another install)."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("import sys; print(sys.executable)")]
    NotebookClient(nb, timeout=60, kernel_name="python3").execute()
    out = nb.cells[0].outputs[0]["text"].strip()
    assert os.path.realpath(out) == os.path.realpath(sys.executable)
