# evar: the two commands of the README.
#   make demo   set everything up, then run the main job on the embedded default world
#   make test   set everything up, then run ruff, mypy and the test suite
# Both are idempotent: a second run installs nothing and starts at once.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.evar-installed
# Debian libraries MuJoCo's offscreen rendering needs (EGL, with OSMesa as the fallback).
APT_PACKAGES := libegl1 libgl1-mesa-dri libegl-mesa0 libosmesa6
export MUJOCO_GL ?= egl

.PHONY: demo test install system-deps compiler browser clean

demo: compiler
	$(BIN)/evar demo

test: install browser
	$(BIN)/ruff check src tests
	$(BIN)/mypy src
	@$(BIN)/python -m pytest; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests; the suite must never be empty" >&2; fi; \
	exit $$rc

install: system-deps $(STAMP)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# Reinstalled only when pyproject.toml changes.
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade "pip>=24"
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@

system-deps:
	@missing=$$(for p in $(APT_PACKAGES); do \
	    dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing Debian packages for MuJoCo rendering:" $$missing; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else \
	    echo "MuJoCo rendering needs Debian packages; run: sudo apt-get install -y $$missing"; \
	    exit 1; \
	  fi; \
	fi

# A C++ compiler and Python's headers let torch.compile build the recognizer's CPU kernels
# (~1.6x faster inference in `evar demo`/`evar eval`); without them evar runs eager, so a
# failed install only warns.
compiler: install
	@missing=$$(command -v g++ >/dev/null || command -v c++ >/dev/null || echo g++; \
	  $(BIN)/python -c "import sysconfig, os, sys; sys.exit(not os.path.isfile(sysconfig.get_paths()['include'] + '/Python.h'))" \
	  || $(BIN)/python -c "import sys; print(f'python{sys.version_info[0]}.{sys.version_info[1]}-dev')"); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing Debian packages for torch.compile:" $$missing; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null) \
	      || echo "warning: could not install $$missing; evar will run the recognizer eager"; \
	  else \
	    echo "for faster inference (torch.compile) run: sudo apt-get install -y $$missing"; \
	  fi; \
	fi

# Debian's Chromium for the HTML report test (never a browser downloaded by playwright).
browser:
	@if ! command -v chromium >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing Debian's chromium for the report test"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "the report test needs Chromium; run: sudo apt-get install -y chromium (it is skipped without it)"; \
	  fi; \
	fi

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
