# Two entry points for a newcomer (see README):  make demo   and   make test
# Both build a local virtual environment with Python >= 3.12 (drake has no wheel for 3.11) and install
# the exact versions of requirements.lock (every package, transitive ones too), then tensdrake itself.
#   make lock          refresh requirements.lock on purpose (newest versions pyproject.toml allows)
#   make test-latest   the suite (notebooks in full mode too) on the newest versions, in .venv-latest:
#                      a breaking upstream release shows here before a user meets it
#   make test-fast     the suite without the tests marked slow (a developer's check, under a minute)
#   make notebooks     the notebooks in full mode, on the locked versions
#   make docs          the documentation site into docs/_build/html (fails on any warning, a broken link
#                      or a notebook that raises), with the example report of tensdrake demo --quick
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
LATEST := .venv-latest
PYTEST := MPLBACKEND=Agg
# one pytest worker per core (pytest-xdist), a test module's tests on one worker (its fixtures built once)
XDIST  := -n auto --dist loadscope

.PHONY: demo test test-fast install browser lock test-latest notebooks docs clean

# Find a Python >= 3.12: an explicit PYTHON=..., python3.12/python3.13 on PATH, or a pyenv install.
find_python = $(shell \
  for c in $(PYTHON) python3.12 python3.13 \
           $$(ls -d $${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.12*/bin/python 2>/dev/null) \
           $$(ls -d $${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.13*/bin/python 2>/dev/null) python3; do \
    if command -v $$c >/dev/null 2>&1 && $$c -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then \
      command -v $$c; break; fi; done)

define make_venv
	@PYBIN="$(find_python)"; \
	if [ -z "$$PYBIN" ]; then echo "error: no Python >= 3.12 found (set PYTHON=/path/to/python3.12)" >&2; exit 2; fi; \
	echo "using $$PYBIN for $(1)"; \
	[ -x $(1)/bin/python ] || $$PYBIN -m venv $(1)
	$(1)/bin/python -m pip install --quiet --upgrade pip
endef

$(STAMP): pyproject.toml requirements.lock
	@echo "creating $(VENV) with the exact versions of requirements.lock (the first time installs about 1 GB of"
	@echo "packages, a few minutes; later runs reuse it)"
	$(call make_venv,$(VENV))
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps -e . && touch $(STAMP)

install: $(STAMP)

# Headless Chromium for the report's browser test (Debian's package), needed by `make test` only (`make demo`
# writes the report without it): installed when missing and we may (root), saying so first; NO_BROWSER=1
# skips it (the test then skips with the install hint, as it does when it cannot run).
browser:
	@[ -n "$(NO_BROWSER)" ] || command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "make test draws the demo report in a headless browser: installing Debian's chromium with apt-get"; \
	  echo "(once, a few hundred MB; 'make test NO_BROWSER=1' skips it and that test)"; \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null 2>&1 || \
	  (apt-get update -q >/dev/null 2>&1 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null) || \
	  echo "warning: could not install chromium; the browser test will be skipped" >&2; \
	else echo "note: no chromium; the browser test will be skipped (sudo apt-get install chromium)" >&2; fi

demo: $(STAMP)
	$(VENV)/bin/tensdrake demo

test: $(STAMP) browser
	$(PYTEST) $(PY) -m pytest -q $(XDIST)

test-fast: $(STAMP)
	$(PYTEST) $(PY) -m pytest -q $(XDIST) -m "not slow"

lock: $(STAMP)
	$(PY) -m pip install --quiet uv
	$(VENV)/bin/uv pip compile pyproject.toml --all-extras --upgrade --python-version 3.12 \
	  --python-platform x86_64-manylinux_2_34 -o requirements.lock

test-latest:
	$(call make_venv,$(LATEST))
	$(LATEST)/bin/python -m pip install --quiet --upgrade --upgrade-strategy eager -e ".[test,notebooks,bench]"
	$(LATEST)/bin/python -m pip freeze --exclude-editable > $(LATEST)/versions.txt
	TENSDRAKE_FULL_NOTEBOOKS=1 $(PYTEST) $(LATEST)/bin/python -m pytest -q $(XDIST)

# every notebook top to bottom as a reader runs it (full grids), besides the suite's shortened mode
notebooks: $(STAMP)
	TENSDRAKE_FULL_NOTEBOOKS=1 $(PYTEST) $(PY) -m pytest -q tests/test_notebooks.py

# the notebooks run in the suite's shortened mode (TENSDRAKE_FULL_NOTEBOOKS=1: the full grids)
docs: $(STAMP)
	rm -rf docs/_build/extra
	$(VENV)/bin/tensdrake demo --quick --no-progress --out docs/_build/extra/demo
	$(PY) -m sphinx -b html -W --keep-going -j auto docs docs/_build/html

clean:
	rm -rf $(VENV) $(LATEST) docs/_build
