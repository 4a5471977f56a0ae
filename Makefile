# Two entry points: `make run` (install and start the main thing) and `make test` (install what
# the tests need and run the whole suite, slow closed-loop tests included).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin

.PHONY: install install-test system-test-deps run test bench

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

install: $(BIN)/python
	$(BIN)/pip install --quiet -c constraints.txt -e .

install-test: $(BIN)/python
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'

# Debian's chromium drives the browser tests (Playwright never downloads a browser here).
system-test-deps:
	@command -v chromium >/dev/null 2>&1 || { apt-get update && apt-get install -y --no-install-recommends chromium; }

run: install
	$(BIN)/uuv serve

test: install-test system-test-deps
	$(BIN)/pytest -q

bench: install
	$(BIN)/uuv bench
