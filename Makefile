# coopgen: derive -> generate -> simulate. Every target sets itself up in .venv.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip install --progress-bar on
# sympy's CSE and set iteration must not vary between runs: generated/ is compared byte for byte.
export PYTHONHASHSEED := 0

.PHONY: setup setup-test generate test test-slow demo lint docs bench bench-run clean

# The main job needs the runtime, the derivation and the plots; the tests add Pinocchio, MuJoCo,
# example-robot-data, the notebook tools (about 1.3 GB more).
setup: $(VENV)/.installed-demo
setup-test: $(VENV)/.installed-test

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) --upgrade pip

$(VENV)/.installed-demo: pyproject.toml | $(VENV)/bin/python
	@echo "installing coopgen with the derive and plots extras into $(VENV) ..."
	$(PIP) -e '.[derive,plots]'
	touch $@

$(VENV)/.installed-test: pyproject.toml $(VENV)/.installed-demo
	@echo "installing the test and docs extras into $(VENV) (a large download, once) ..."
	$(PIP) -e '.[derive,plots,test,docs]'
	touch $@

# Re-derives only the systems whose description or derivation sources changed (index.json).
generate: setup
	$(PY) -m coopgen_derive.generate

test: setup-test
	$(PY) -m ruff check .
	$(PY) -m pytest

test-slow: setup-test
	$(PY) -m pytest -m slow

# The paper's Figs. 2-7: (line, semicircle) x (adaptive, robust, computed torque), into results/.
demo: generate
	$(PY) -m coopgen reproduce --out results

lint: setup-test
	$(PY) -m ruff check .

# Execute the derivation notebooks (derivation/notebooks/*.py) into build/docs/ as .ipynb and HTML.
docs: setup-test
	$(PY) -m coopgen_derive.notebooks.build --out build/docs

# Per-call time of H, forward dynamics and Y: generated C (C loop, ctypes), CasADi, Pinocchio, lambdify;
# the recursive forms' C against Pinocchio's C++ on the Panda, the UR5 and the paper arm; then the
# fast path: a whole run in C against a MuJoCo-stepped loop, Model.Y against Pinocchio from Python,
# stacked against looped calls, sweep runs per second, reproduce's wall clock; a cell's whole run in
# C against its CasADi engine and a MuJoCo loop (`bench_cell.py`, whose quick mode runs in
# `make test-slow`, where the cells' C is compiled anyway).
# `make bench-run BENCH_FLAGS=--quick` (no set-up) is what the tests run.
bench: setup-test
	$(MAKE) bench-run
	$(PY) bench/bench_recursive.py --robot ur5
	$(PY) bench/bench_recursive.py --robot paper-arm
	$(PY) bench/bench_cell.py --cell two-ur5
	$(PY) bench/bench_cell.py --cell two-panda

bench-run:
	$(PY) bench/bench_dynamics.py $(BENCH_FLAGS)
	$(PY) bench/bench_recursive.py $(BENCH_FLAGS)
	$(PY) bench/bench_fastpath.py $(BENCH_FLAGS)

clean:
	rm -rf $(VENV) build results .pytest_cache
