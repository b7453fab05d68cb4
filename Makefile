# hexaplan: `make demo` plans, checks and exports the bundled tripod example;
# `make test` runs lint, type checks and the whole test suite. Each makes its own venv.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
OUT    ?= out

.PHONY: demo test lint bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,sim,render]'
	touch $@

demo: $(VENV)/.installed
	$(PY) examples/paper_points.py
	$(VENV)/bin/hexaplan plan examples/gaits/tripod.yaml -o $(OUT)/tripod/plan
	$(VENV)/bin/hexaplan check $(OUT)/tripod/plan/trajectory.csv --robot examples/robots/paper-hexapod.yaml
	$(VENV)/bin/hexaplan export examples/gaits/tripod.yaml -o $(OUT)/tripod/firmware \
		--target pic18 --target pic18-player --target pca9685 --target arduino --target ssc32 \
		--target maestro

lint: $(VENV)/.installed
	$(PY) -m ruff check planner gaits firmware_export tests examples
	$(PY) -m mypy

test: lint
	$(PY) -m pytest

bench: $(VENV)/.installed
	$(VENV)/bin/hexaplan bench

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
