# Two entry points: `make run` (install and start the main thing) and `make test` (install what
# the tests need and run the whole suite, slow closed-loop tests included).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin

.PHONY: install install-test run test bench

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

install: $(BIN)/python
	$(BIN)/pip install --quiet -c constraints.txt -e .

install-test: $(BIN)/python
	$(BIN)/pip install --quiet -c constraints.txt -e '.[test]'

run: install
	$(BIN)/uuv serve

test: install-test
	$(BIN)/pytest -q

bench: install
	$(BIN)/uuv bench
