# tether_deployer: set-up, build, lint, test, demo.
#   make test   set everything up (venv, messages, package), lint, run the tests
#   make demo   set up, run the default mission through the ROS 2 nodes, reproduce the paper
# Each set-up step leaves a stamp in $(VENV) and is redone only when its inputs change.
# ROS 2 comes from PyPI wheels in $(VENV), unless a ROS 2 install is sourced (ROS_DISTRO set and
# `python3 -c 'import rclpy'` works): then that ROS is used (see tools/ros_mode.sh).

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := test

VENV   ?= .venv
PY     := $(VENV)/bin/python
BUILD  := build
MODE   := $(shell bash tools/ros_mode.sh)

MODE_FILE     := $(BUILD)/ros-mode
STAMP_VENV    := $(VENV)/.stamp-venv
STAMP_MSGS    := $(VENV)/.stamp-msgs
STAMP_INSTALL := $(VENV)/.stamp-install

# Rewritten only when the mode changes, so a switch wheels <-> system ROS rebuilds everything.
$(shell mkdir -p $(BUILD) && { echo $(MODE) | cmp -s - $(MODE_FILE) || echo $(MODE) > $(MODE_FILE); })

MSG_FILES     := $(shell find msg_defs -type f -not -name '*~' | sort)
PKG_FILES     := setup.py setup.cfg package.xml resource/tether_deployer \
                 $(wildcard config/*.yaml launch/*.launch.py)

.PHONY: venv msgs install setup lint test demo bench clean

venv: $(STAMP_VENV)
msgs: $(STAMP_MSGS)
install: $(STAMP_INSTALL)
setup: $(STAMP_VENV) $(STAMP_MSGS) $(STAMP_INSTALL)

$(STAMP_VENV): requirements.txt constraints.txt tools/setup_venv.sh tools/ros_mode.sh $(MODE_FILE)
	bash tools/setup_venv.sh $(VENV)
	@touch $@

$(STAMP_MSGS): $(STAMP_VENV) $(MSG_FILES) tools/build_msgs.sh tools/fix_rosidl_paths.py
	bash tools/build_msgs.sh $(VENV) $(BUILD)/msg_defs
	@touch $@

# Editable install (PEP 660): changes under tether_deployer/ need no reinstall. Console scripts
# go to $(VENV)/bin: the PEP 660 path ignores setup.cfg's [develop]/[install] script folders,
# which are for colcon / ros2 run (pip's legacy `setup.py develop` path would honour them and put
# the scripts in $(VENV)/lib/tether_deployer, hence --use-pep517).
$(STAMP_INSTALL): $(STAMP_VENV) $(PKG_FILES)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation \
	    --use-pep517 -e . 2>&1 | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
	@test -x $(VENV)/bin/tether-deployer || { echo "console script missing in $(VENV)/bin"; exit 1; }
	@touch $@

lint: $(STAMP_VENV)
	$(VENV)/bin/ruff check tether_deployer faultlab test bench tools
	$(VENV)/bin/lint-imports

# -n auto --dist loadfile: one worker a core, each test file on one worker (a file's missions,
# flown once in its module fixtures, are not flown again by a second worker)
test: setup lint
	$(PY) -m pytest -q -n auto --dist loadfile --durations=15 test

demo: setup
	$(PY) -m tether_deployer mission --config config/aslanov2015.yaml
	$(PY) -m tether_deployer reproduce --out out/reproduce > /dev/null
	@echo "paper reproduction (figures and table): out/reproduce/reproduction.md"

bench: setup
	$(PY) bench/run.py

clean:
	rm -rf $(VENV) $(BUILD) install log out .pytest_cache .ruff_cache *.egg-info
	find . -path ./.git -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +
