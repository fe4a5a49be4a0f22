# ltsc: one-command setup, demo, tests and benchmarks on a fresh Debian 12 + Python 3.11 machine.
#   make demo    set up everything (first time), then run the paper scenario demo
#   make test    set up everything (first time), then lint, type-check and run all tests
# Re-running is fast: each step has a stamp and only re-runs when its inputs changed.

PYTHON ?= python3
VENV ?= .venv
BUILD ?= build
DURATION ?= 120
SHELL := /bin/bash

VPY := $(VENV)/bin/python
STAMP_DEPS := $(VENV)/.stamp-deps
STAMP_MSGS := $(VENV)/.stamp-msgs
STAMP_PKGS := $(VENV)/.stamp-pkgs
MSGS_SRC := $(wildcard ltsc_msgs/msg/*.msg ltsc_msgs/srv/*.srv) ltsc_msgs/CMakeLists.txt ltsc_msgs/package.xml
PKG_SETUP := ltsc_control/setup.py ltsc_ftsensor_sim/setup.py ltsc_gui_bridge/setup.py
# Only a process's own environment is touched: the ROS wheels' bootstrapper sets the library path.
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: setup demo test lint typecheck pytest bench colcon browser screenshots clean distclean

setup: $(STAMP_PKGS)

$(STAMP_DEPS): requirements.txt
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q -r requirements.txt
	@touch $@

# ltsc_msgs (ament_cmake + rosidl) built against the wheels and installed into the venv,
# which is itself a ROS prefix (share/, lib/, ament index).
$(STAMP_MSGS): $(STAMP_DEPS) $(MSGS_SRC)
	@mkdir -p $(BUILD)/ltsc_msgs
	source tools/venv_env.sh $(VENV) && cmake -S ltsc_msgs -B $(BUILD)/ltsc_msgs \
	    -DCMAKE_INSTALL_PREFIX=$(abspath $(VENV)) -DPython3_EXECUTABLE=$(abspath $(VPY)) \
	    -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release > $(BUILD)/ltsc_msgs/configure.log \
	    || { cat $(BUILD)/ltsc_msgs/configure.log; exit 1; }
	source tools/venv_env.sh $(VENV) && cmake --build $(BUILD)/ltsc_msgs -j 2 > $(BUILD)/ltsc_msgs/build.log \
	    || { tail -50 $(BUILD)/ltsc_msgs/build.log; exit 1; }
	cmake --install $(BUILD)/ltsc_msgs > /dev/null
	@touch $@

# The three ament_python packages, editable, so `ltsc`, the node executables and the
# modules come from this checkout.
$(STAMP_PKGS): $(STAMP_MSGS) $(PKG_SETUP)
	$(VPY) -m pip install -q --no-deps --no-build-isolation \
	    -e ./ltsc_control -e ./ltsc_ftsensor_sim -e ./ltsc_gui_bridge
	@touch $@

# Debian's Chromium for the browser tests (no browser download at run time).
browser:
	@command -v chromium > /dev/null || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium > /dev/null; }

demo: setup
	$(VENV)/bin/ltsc demo --duration $(DURATION)

lint: setup
	$(VPY) -m ruff check .
	$(VPY) -m ruff format --check .

typecheck: setup
	$(VPY) -m mypy

pytest: setup browser
	$(VPY) -m pytest

test: lint typecheck pytest

bench: setup
	$(VPY) bench/run_all.py

# Build the whole workspace with colcon against the wheels (what a ROS user does).
colcon: setup
	source tools/venv_env.sh $(VENV) && $(VENV)/bin/colcon --log-base build-colcon/log build \
	    --build-base build-colcon/build --install-base build-colcon/install \
	    --cmake-args -DPython3_EXECUTABLE=$(abspath $(VPY)) -DBUILD_TESTING=OFF

clean:
	rm -rf $(BUILD) build-colcon .pytest_cache .mypy_cache .ruff_cache

distclean: clean
	rm -rf $(VENV)

# The README's GUI screenshots (docs/images), from the browser acceptance test.
screenshots: setup browser
	LTSC_SCREENSHOT_DIR=$(abspath docs/images) $(VPY) -m pytest tests/gui/test_gui_acceptance.py
