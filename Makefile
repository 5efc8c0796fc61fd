# Quick start:  make run   (install, then API + worker on SQLite and a local Redis)
#               make test  (install with test extras, then the whole test suite)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: install test test-fast lint run sweep-example bench bench-service

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

install: $(BIN)/activate
	$(BIN)/pip install -q -e ".[test]"

run: install
	$(BIN)/python -m app.local

test: install
	$(BIN)/python -m pytest -q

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
