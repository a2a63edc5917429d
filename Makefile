# coopgen: derive -> generate -> simulate. Every target sets itself up in .venv.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
# sympy's CSE and set iteration must not vary between runs: generated/ is compared byte for byte.
export PYTHONHASHSEED := 0

.PHONY: setup generate test demo lint docs bench clean

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[derive,plots,test,docs]'
	touch $@

generate: setup
	$(PY) -m coopgen_derive.generate

test: setup
	$(PY) -m ruff check .
	$(PY) -m pytest

# The paper's Figs. 2-7: (line, semicircle) x (adaptive, robust) on "paper", into results/.
demo: generate
	$(PY) -m coopgen reproduce --out results

lint: setup
	$(PY) -m ruff check .

# Execute the derivation notebooks (derivation/notebooks/*.py) into build/docs/ as .ipynb and HTML.
docs: setup
	$(PY) -m coopgen_derive.notebooks.build --out build/docs

# Per-call time of H, forward dynamics and Y: generated C (C loop, ctypes), CasADi, Pinocchio, lambdify.
bench: setup
	$(PY) bench/bench_dynamics.py

clean:
	rm -rf $(VENV) build results .pytest_cache
