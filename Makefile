# hexaplan: `make demo` plans, checks and exports the bundled tripod example;
# `make test` runs lint, type checks and the whole test suite. Each makes its own venv
# from requirements.lock (every package pinned with its hashes, the build backend too),
# so a tool's new release never changes what a fresh clone installs.
#   make lock         refresh requirements.lock to the newest releases (then run make test)
#   make test-latest  the suite on the newest releases, unlocked (for maintainers, not CI)
#   make test-fast    the suite without the tests marked slow, tools or browser
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
OUT    ?= out
EXTRAS  = test,sim,render,bench,urdf,ros2,gamepad
# the resolver make lock runs, pinned like everything else
UV_VERSION = 0.13.15
LOCK_FLAGS = --extra test --extra sim --extra render --extra bench --extra urdf --extra ros2 --extra gamepad \
	--python-version 3.11 \
	--generate-hashes --quiet

.PHONY: demo test test-fast test-latest lint bench lock clean

$(VENV)/.installed: requirements.lock pyproject.toml
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check --require-hashes --no-deps \
		-r requirements.lock
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m pip check
	touch $@

demo: $(VENV)/.installed
	$(PY) examples/paper_points.py
	$(VENV)/bin/hexaplan plan examples/gaits/tripod.yaml -o $(OUT)/tripod/plan
	$(VENV)/bin/hexaplan check $(OUT)/tripod/plan/trajectory.csv examples/robots/paper-hexapod.yaml
	$(VENV)/bin/hexaplan export examples/gaits/tripod.yaml -o $(OUT)/tripod/firmware \
		--target pic18 --target pic18-player --target pca9685 --target arduino --target ssc32 \
		--target maestro

lint: $(VENV)/.installed
	$(PY) -m ruff check planner gaits firmware_export tests examples
	$(PY) -m mypy

test: lint
	$(PY) -m pytest

test-fast: lint
	$(PY) -m pytest -m "not slow and not tools and not browser"

bench: $(VENV)/.installed
	$(VENV)/bin/hexaplan bench

.venv-tools/bin/uv:
	$(PYTHON) -m venv .venv-tools
	.venv-tools/bin/python -m pip install -q --disable-pip-version-check uv==$(UV_VERSION)

lock: .venv-tools/bin/uv
	printf 'setuptools>=77\n' | .venv-tools/bin/uv pip compile pyproject.toml - $(LOCK_FLAGS) \
		--upgrade -o requirements.lock

test-latest:
	rm -rf .venv-latest
	$(PYTHON) -m venv .venv-latest
	.venv-latest/bin/python -m pip install -q --upgrade pip
	.venv-latest/bin/python -m pip install -q --upgrade -e '.[$(EXTRAS)]'
	.venv-latest/bin/python -m pip freeze --exclude-editable
	.venv-latest/bin/python -m ruff check planner gaits firmware_export tests examples
	.venv-latest/bin/python -m mypy
	.venv-latest/bin/python -m pytest

clean:
	rm -rf $(VENV) .venv-tools .venv-latest $(OUT) .pytest_cache .mypy_cache .ruff_cache
