# Two commands do all the set-up on a fresh machine with Python 3.11 and make:
#   make run    creates .venv from the pinned versions and runs the default experiment
#   make test   runs the test suite (the fast tier; `make test-slow` runs the slow one)
PY ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

$(BIN)/.installed: pyproject.toml requirements.lock
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -r requirements.lock
	$(BIN)/pip install -q --no-deps -e .
	touch $@

.PHONY: install run test test-slow test-all
install: $(BIN)/.installed

run: install
	$(BIN)/python -m pipeline +experiment=two_obstacles

test: install
	$(BIN)/python -m pytest -q

test-slow: install
	$(BIN)/python -m pytest -q -m slow

test-all: install
	$(BIN)/python -m pytest -q -m "slow or not slow"
