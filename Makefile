# Two entry points for a newcomer (see README):  make demo   and   make test
# Both build a local virtual environment with Python >= 3.12 (drake has no wheel for 3.11).
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test install clean

# Find a Python >= 3.12: an explicit PYTHON=..., python3.12/python3.13 on PATH, or a pyenv install.
find_python = $(shell \
  for c in $(PYTHON) python3.12 python3.13 \
           $$(ls -d $${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.12*/bin/python 2>/dev/null) \
           $$(ls -d $${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.13*/bin/python 2>/dev/null) python3; do \
    if command -v $$c >/dev/null 2>&1 && $$c -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then \
      command -v $$c; break; fi; done)

$(STAMP): pyproject.toml
	@PYBIN="$(find_python)"; \
	if [ -z "$$PYBIN" ]; then echo "error: no Python >= 3.12 found (set PYTHON=/path/to/python3.12)" >&2; exit 2; fi; \
	echo "using $$PYBIN"; \
	[ -x $(PY) ] || $$PYBIN -m venv $(VENV); \
	$(PY) -m pip install --quiet --upgrade pip && \
	$(PY) -m pip install --quiet -e ".[test]" && touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/tensdrake info manipulator

test: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q

clean:
	rm -rf $(VENV)
