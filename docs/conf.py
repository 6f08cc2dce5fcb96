"""Sphinx configuration of the tensdrake documentation (``make docs`` builds it into docs/_build/html).

The build is strict: ``-W --keep-going`` turns every warning into a failure, the local link check
(``_ext/local_links.py``) fails on a link to a page or file that the site does not have, and a notebook
that raises fails the build. Nothing is fetched from the network.
"""

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "tensdrake"
author = "the tensdrake authors"
copyright = "the tensdrake authors, BSD-3-Clause"

extensions = [
    "myst_nb",                      # Markdown pages (MyST) and notebooks, executed at build time
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",          # Google-style docstrings (Args:, Returns:, Raises:)
    "sphinx.ext.mathjax",
    "docstring_layout",             # aligned tables in docstrings kept aligned
    "scenario_reference",           # the scenario keys, generated from the dataclasses
    "local_links",                  # every relative link of the built site must resolve
]

exclude_patterns = ["_build", "**.ipynb_checkpoints", "notebooks/README.md", "Thumbs.db", ".DS_Store"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# Notebooks: executed by the build, in the shortened mode the suite uses unless the full grids are asked
# for (TENSDRAKE_FULL_NOTEBOOKS=1); a cell that raises fails the build.
if os.environ.get("TENSDRAKE_FULL_NOTEBOOKS") != "1":
    os.environ["TENSDRAKE_TEST"] = "1"
os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"   # the kernel inherits it
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_timeout = 1200 if os.environ.get("TENSDRAKE_FULL_NOTEBOOKS") == "1" else 120   # per cell, s
nb_kernel_rgx_aliases = {".*": "python3"}
nb_merge_streams = True

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_inherit_docstrings = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True      # Attributes: as fields (autodoc documents the dataclass fields themselves)

html_theme = "furo"
html_title = "tensdrake"
html_static_path = ["_static"]
html_css_files = ["tensdrake.css"]
smartquotes = False          # "--flag" stays two hyphens in prose
html_show_sourcelink = False

# The example report of `tensdrake demo --quick`, copied in as demo/ when `make docs` has written it
# (docs/_build/extra/demo); the demo page then links to it (tag demo_report).
EXTRA = HERE / "_build" / "extra"
html_extra_path = []
if (EXTRA / "demo" / "index.html").exists():
    html_extra_path.append(str(EXTRA))
    tags.add("demo_report")  # noqa: F821 (Sphinx provides tags in conf.py)
