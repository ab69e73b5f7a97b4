# fo_quad: the two commands of the README.
#   make run   - the main job (default scenario, analysed)
#   make test  - the house rules (ruff, import layers) and the whole test suite (what .ci/run calls)
#   make test-fast - the pure core only: no DDS, no slow sweeps (seconds, for the edit loop)
# Both create their own virtual environment in .venv on first use.

PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.deps-installed
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: run sim test test-fast install clean lint layers bench

$(STAMP): setup.py
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (set PYTHON=...)"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check ".[ros,test]"
	touch $(STAMP)

# Non-editable install, so the package's data files (config, ament index marker)
# land in the environment exactly as a user gets them.
install: $(STAMP)
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps --force-reinstall .

run: install
	$(BIN)/fo-quad run --config config/default.yaml

test: install lint layers
	$(BIN)/pytest -q -p no:cacheprovider --durations=25 test

test-fast: install
	$(BIN)/pytest -q -p no:cacheprovider -m "not ros and not slow" test

sim: install
	$(BIN)/fo-quad sim --config config/default.yaml

bench: install
	$(BIN)/fo-quad bench

lint: $(STAMP)
	$(BIN)/ruff check .

# The import contracts of .importlinter: msgs <- control <- sim, rclpy only under ros/.
layers: install
	$(BIN)/lint-imports --no-cache

clean:
	rm -rf $(VENV) build *.egg-info
