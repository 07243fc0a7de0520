# The two set-up commands of the README. Both install what is missing first: Debian's
# libode-dev (the ODE shim is compiled against it) and chromium (the report's browser
# test), with apt-get as root, and .venv at the repository root with gaitbench and its
# Python dependencies.
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: evolve test test-slow test-all bench docs lint system

system:
	@{ pkg-config --exists ode 2>/dev/null && command -v chromium >/dev/null; } || { \
	  echo "installing libode-dev, pkg-config and chromium with apt-get"; \
	  DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libode-dev pkg-config chromium; }

$(STAMP): pyproject.toml setup.py backends/ode/shim.c | system
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -e '.[test,cluster,peer,docs]'
	touch $(STAMP)

evolve: system $(STAMP)  ## the main job: evolve a gait with the embedded defaults, then write the report
	$(VENV)/bin/gaitbench evolve

test: system $(STAMP)  ## the test suite (real engines), on every core (pytest-xdist, one file per worker)
	$(VENV)/bin/pytest -n auto --dist loadfile

test-slow: system $(STAMP)  ## what make test leaves out: slow (the main job re-evolved), cluster (Ray), benchmark
	$(VENV)/bin/pytest -m 'slow or cluster or benchmark'

test-all: test test-slow  ## every test: make test, then make test-slow

bench: system $(STAMP)  ## speed ratios against each bare engine
	$(VENV)/bin/gaitbench bench --backend all

lint: $(STAMP)  ## ruff: the linter and the formatter's check (pyproject.toml says which rules and why)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

docs: system $(STAMP)  ## the manual, as CI builds it: a broken link or a page outside the navigation fails
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet --site-dir build/site
