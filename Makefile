# Two entry points: `make run` (install and start the main thing) and `make test` (install what
# the tests need, check style and types, and run the whole suite, slow closed-loop tests included).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
SERVE_ARGS ?=

.PHONY: install install-test system-test-deps lint run test bench studies

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# Installing is redone only when the dependencies change (the package itself is installed editable).
$(VENV)/.installed: pyproject.toml constraints.txt | $(BIN)/python
	$(BIN)/pip install --quiet -c constraints.txt -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml constraints.txt | $(BIN)/python
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'
	touch $@

install: $(VENV)/.installed

install-test: $(VENV)/.installed-test

# Debian's chromium drives the browser tests (Playwright never downloads a browser here); Debian's
# postgresql gives the binaries of the throwaway clusters the tests start (app/api/pgcluster.py).
# postgresql-common comes first, told to create no cluster of its own: nothing is left running.
PG_INITDB := $(wildcard /usr/lib/postgresql/*/bin/initdb)
system-test-deps:
	@command -v chromium >/dev/null 2>&1 || { apt-get update && apt-get install -y --no-install-recommends chromium; }
	@test -n "$(PG_INITDB)" || { apt-get update \
		&& apt-get install -y --no-install-recommends postgresql-common \
		&& sed -ri 's/^#?\s*create_main_cluster\b.*/create_main_cluster = false/' /etc/postgresql-common/createcluster.conf \
		&& apt-get install -y --no-install-recommends postgresql; }

# Style (ruff), types (mypy: strict on app/sim, app/control and app/config) and the direction of
# imports (import-linter's contracts); each configured in pyproject.toml.
lint: install-test
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

# `make run SERVE_ARGS="--host 0.0.0.0"` passes options to `uuv serve` (the Dockerfile does).
run: install
	$(BIN)/uuv serve $(SERVE_ARGS)

# The suite, then its outcome tests (verdicts, settling, counts of events: marked `outcome`) again with
# every run started PERTURB m off its pose (UUV_PERTURB, app/config/environment.py): a stand-in for
# another CPU's rounding, so that an outcome decided by this machine's rounding fails here, not there.
# Each pass prints its 20 slowest tests.
PERTURB ?= 1e-9
test: install-test system-test-deps lint
	$(BIN)/pytest -q --durations=20
	UUV_PERTURB=$(PERTURB) $(BIN)/pytest -q -m outcome --durations=20

bench: install
	$(BIN)/uuv bench

# The committed docking studies (docs/docking-study/*/), made again with the commands their study.md
# records (about 6 minutes on 2 cores: 3 studies of 200 runs, each run twice for the robustness check).
studies: install
	$(BIN)/python -m scripts.regenerate_studies
