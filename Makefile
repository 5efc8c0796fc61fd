# Quick start:  make run   (install with the service extra, then API + worker on SQLite and a local Redis)
#               make test  (install with the test extras, then the whole test suite)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: install install-service test test-fast lint run sweep-example bench bench-service

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

install: $(BIN)/activate
	$(BIN)/pip install -q -e ".[test]"

install-service: $(BIN)/activate
	$(BIN)/pip install -q -e ".[service]"

run: install-service
	$(BIN)/python -m app.local

# Two processes (pytest-xdist), a test file on one of them: the service tests mostly wait for processes they
# started, and the install tests for pip, so the suite takes about half as long on 2 cores.
test: install
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

# The solver and the command line alone: no service processes, no browser, no fresh installs.
test-fast: install
	$(BIN)/python -m pytest -q -m "not service and not browser and not install"

# Lint, types (solver/) and the import graph (layers, no circles).
lint: install
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python scripts/check_imports.py
	$(BIN)/python scripts/case_reference.py --check

sweep-example: install
	$(BIN)/ttbi sweep examples/cases/lou2007-ex1-full.json --out out/ex1 --workers 2 --plot

bench: install
	$(BIN)/python bench/bench_sweep.py

bench-service: install
	$(BIN)/python bench/bench_service.py
