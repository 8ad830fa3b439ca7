# Two set-up-and-go targets: `make run` (the main mission in simulation) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PIP := $(BIN)/pip install --disable-pip-version-check -q -c constraints.txt
export MUJOCO_GL ?= egl

.PHONY: run test lint bench venv venv-dev sysdeps clean

# Headless MuJoCo rendering needs EGL + Mesa from Debian; install only what is missing.
SYSDEPS := libegl1 libegl-mesa0 libgl1-mesa-dri
sysdeps:
	@missing=""; for p in $(SYSDEPS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing$$missing"; \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq $$missing; \
	  else sudo apt-get update -qq && sudo apt-get install -y -qq $$missing; fi; \
	fi

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) --upgrade pip >/dev/null 2>&1 || true

# The stamps re-run pip whenever the package metadata or the pins change.
$(VENV)/.installed: $(BIN)/python setup.cfg constraints.txt
	$(PIP) torch==2.13.0
	$(PIP) -e .
	@touch $@

$(VENV)/.installed-dev: $(VENV)/.installed
	$(PIP) -e '.[dev]'
	@touch $@

venv: sysdeps $(VENV)/.installed
venv-dev: sysdeps $(VENV)/.installed-dev

# The main job: assemble the Soma cube in simulation; the summary ends with the log's path.
MISSION ?= trees/missions/assemble_cube.yaml
run: venv
	$(BIN)/soma run $(MISSION)

test: venv-dev
	$(BIN)/python -m pytest -n 2 -q

lint: venv-dev
	$(BIN)/ruff check .

bench: venv-dev
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
