# Two commands do all the set-up on a fresh machine with Python 3.11 and make:
#   make run    creates .venv from the pinned versions and runs the default experiment
#   make test   runs the test suite (the fast tier; `make test-slow` runs the slow one)
PY ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
# One BLAS thread per process: the arrays are small and the test workers share 2 cores.
export OMP_NUM_THREADS := 1
export OPENBLAS_NUM_THREADS := 1

$(BIN)/.installed: pyproject.toml requirements.lock
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -r requirements.lock
	$(BIN)/pip install -q --no-deps -e .
	$(BIN)/python -m stemsolver.compiled.warm
	touch $@

.PHONY: install viewer-driver browser run test test-slow test-all reference pictures figures study mutants
install: $(BIN)/.installed

# The software Vulkan driver lets the Rerun viewer run headless (pictures and their test).
viewer-driver:
	@dpkg -s mesa-vulkan-drivers >/dev/null 2>&1 || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    (apt-get update -qq && apt-get install -y -qq mesa-vulkan-drivers >/dev/null) || \
	    echo "note: mesa-vulkan-drivers not installed: the viewer picture test will be skipped"; }

# Debian's chromium, for the test that opens the served web viewer in a real headless browser.
browser:
	@dpkg -s chromium >/dev/null 2>&1 || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    (apt-get update -qq && apt-get install -y -qq chromium >/dev/null) || \
	    echo "note: chromium not installed: the browser test of the web viewer will be skipped"; }

run: install
	$(BIN)/python -m pipeline +experiment=two_obstacles

test: install viewer-driver browser
	CI=1 $(BIN)/python -m pytest -q -n 2

test-slow: install viewer-driver browser
	CI=1 $(BIN)/python -m pytest -q -n 2 -m slow

test-all: install viewer-driver browser
	CI=1 $(BIN)/python -m pytest -q -n 2 -m "slow or not slow"

reference: install
	$(BIN)/python -m pipeline.studies.reference

figures: install
	$(BIN)/python -m pipeline.studies.figures

pictures: install viewer-driver
	$(BIN)/python -m pipeline.studies.pictures

study: install
	$(BIN)/python -m pipeline.studies accuracy

# Mutation testing (on demand, not in CI): mutmut plants one change at a time in a copy under
# mutants/<module>/ and runs the tests that exercise that module (tools/mutation.py, MODULES
# there; [tool.mutmut] in pyproject.toml for the rest), one module after the other, one worker; a
# module with compiled kernels runs with NUMBA_DISABLE_JIT=1 (its kernels are mutated as plain Python).
# `make mutants MODULES=stemsolver/regular/forces.py` restricts it to some modules; the score table is
# `$(BIN)/python tools/mutation.py results` and, committed, in docs/mutation.md.
MODULES ?=
mutants: install
	$(BIN)/python tools/mutation.py run $(MODULES)
