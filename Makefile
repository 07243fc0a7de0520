# The two set-up commands of the README. Both create .venv at the repository root first.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml setup.py backends/ode_shim.c
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e '.[test]'
	touch $(STAMP)

.PHONY: evolve test bench
evolve: $(STAMP)  ## the main job: evolve a gait with the embedded defaults
	$(VENV)/bin/gaitbench evolve

test: $(STAMP)  ## the whole test suite (real engines, a few minutes)
	$(VENV)/bin/pytest

bench: $(STAMP)  ## speed ratios against the bare engine
	$(VENV)/bin/gaitbench bench
