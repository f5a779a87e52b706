# preference_advice_ros: one-command set-up, checks and runs (docs/install.md explains it).
#
#   make test     set up .venv if needed, then ruff + the whole pytest suite
#   make run      set up, then run the paper's experiments into results/
#   make demo     set up, then two robot processes exchange advice over DDS
#   make colcon   build the workspace (this package + msg_schemas) with colcon into install/
#
# Set-up is a chain of stamp files in .venv/.stamps, each keyed on its inputs, so a second
# `make test` does no set-up work and editing one input redoes only what depends on it:
#   requirements.txt                 -> .venv with the pinned wheels
#   msg_schemas/** (files and list)  -> preference_advice_interfaces built into .venv (CMake)
#   setup.py setup.cfg package.xml   -> this package installed editable into .venv
#   ../shared/ros2-tools/** (if there) -> the real ros2 tools (ros2cli, launch, launch_testing)
#                                       in .venv, for the tests that drive the project as a
#                                       ROS user does (`make test` only; ROS2_TOOLS=DIR)

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:

PYTHON ?= python3
PYTEST_ARGS ?=
# Parallel pytest workers (pytest-xdist); 0 runs the suite in one process.
TEST_WORKERS ?= 2
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

VENV := .venv
V := $(CURDIR)/$(VENV)
BIN := $(V)/bin
STAMPS := $(VENV)/.stamps
PIP_INSTALL := $(BIN)/python -m pip install --no-input --progress-bar off

# The ament/rosidl CMake modules come from the wheels inside the venv, not from /opt/ros.
ROS_BUILD_ENV := AMENT_PREFIX_PATH=$(V) CMAKE_PREFIX_PATH=$(V) PATH=$(BIN):$$PATH
ROS_CMAKE_ARGS := -DPython3_EXECUTABLE=$(BIN)/python -DBUILD_TESTING=OFF

MSG_FILES := $(sort $(shell find msg_schemas -type f))
PACKAGE_FILES := setup.py setup.cfg package.xml resource/preference_advice_ros
# ros2cli, launch and launch_testing are not on PyPI; their unmodified jazzy sources and an
# installer live beside the project (../shared/ros2-tools/README.md). Where that folder is
# absent, `make test` goes on without them (the tests that need them then say so).
ROS2_TOOLS ?= ../shared/ros2-tools
HAVE_ROS2_TOOLS := $(wildcard $(ROS2_TOOLS)/install.sh)

.PHONY: help venv ros2-tools test lint run demo colcon clean distclean FORCE

help:  ## list the targets
	@grep -E '^[a-z0-9-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([a-z0-9-]+):.*## /  make \1\t/'

venv: $(STAMPS)/package  ## set up .venv from nothing (idempotent, incremental)

$(STAMPS)/requirements: requirements.txt
	@# The ROS wheels are built for CPython 3.11; refuse any other interpreter clearly.
	@test -x $(BIN)/python || $(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
	  || { echo "make: $(PYTHON) is not Python 3.11 (the ROS 2 Jazzy wheels need it);" \
	            "run: make PYTHON=/path/to/python3.11 ..." >&2; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP_INSTALL) -r requirements.txt
	mkdir -p $(STAMPS) && touch $@

# The list of msg_schemas files is an input too, so deleting or adding a file rebuilds.
$(STAMPS)/msg_schemas.files: FORCE
	@mkdir -p $(STAMPS)
	@echo '$(MSG_FILES)' | cmp -s - $@ || echo '$(MSG_FILES)' > $@

# Built from scratch each time: a stale CMake cache would keep deleted interfaces alive.
$(STAMPS)/interfaces: $(STAMPS)/requirements $(STAMPS)/msg_schemas.files $(MSG_FILES)
	rm -rf build/msg_schemas
	$(ROS_BUILD_ENV) cmake -S msg_schemas -B build/msg_schemas -DCMAKE_INSTALL_PREFIX=$(V) \
	  $(ROS_CMAKE_ARGS)
	$(ROS_BUILD_ENV) cmake --build build/msg_schemas --parallel $(JOBS)
	$(ROS_BUILD_ENV) cmake --install build/msg_schemas
	$(BIN)/python -c 'import preference_advice_interfaces.msg, preference_advice_interfaces.srv'
	touch $@

# PEP 660 editable install (console scripts in .venv/bin) with the venv's pinned setuptools.
$(STAMPS)/package: $(STAMPS)/interfaces $(PACKAGE_FILES)
	$(PIP_INSTALL) --no-deps --no-build-isolation --use-pep517 -e .
	touch $@

# Keyed on the content of every file there (as install.sh keys itself), so new sources
# reinstall and an unchanged folder costs one hash, not a start of install.sh.
$(STAMPS)/ros2-tools.key: FORCE
	@mkdir -p $(STAMPS)
	@key=$$(cd $(ROS2_TOOLS) && find . -type f -print0 | sort -z | xargs -0 sha256sum \
	  | sha256sum | cut -c1-16); echo "$$key" | cmp -s - $@ || echo "$$key" > $@

$(STAMPS)/ros2-tools: $(STAMPS)/package $(STAMPS)/ros2-tools.key
	$(ROS2_TOOLS)/install.sh $(VENV)
	touch $@

ros2-tools: $(if $(HAVE_ROS2_TOOLS),$(STAMPS)/ros2-tools,venv)  ## set up, plus the real ros2 tools (ros2cli, launch) from ../shared/ros2-tools if there
	@test -n '$(HAVE_ROS2_TOOLS)' \
	  || echo "make: no $(ROS2_TOOLS)/install.sh: the tests that need ros2/launch will say so"

# mypy keeps its incremental cache in build/mypy: a second run rechecks only what changed.
lint: venv  ## ruff (ruff.toml), then mypy (mypy.ini: strict on core/, world/, experiments/)
	$(BIN)/ruff check .
	$(BIN)/mypy --config-file mypy.ini --cache-dir build/mypy

test: lint ros2-tools  ## set up, lint, then the whole pytest suite (PYTEST_ARGS='-k foo' to pass options)
	$(BIN)/pytest -n $(TEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

run: venv  ## set up, then run the paper's experiments into results/
	$(BIN)/preference-advice experiments --out results

demo: venv  ## set up, then two robot processes exchange advice over DDS
	$(BIN)/preference-advice demo

# The colcon route inside the venv; with a full ROS 2 install see docs/install.md.
# colcon finds a package at a folder and does not look inside it, hence msg_schemas listed.
# MAKEFLAGS: else colcon adds `-l <cpus>` and builds serially on a loaded machine.
colcon: venv  ## build this package and msg_schemas with colcon into build/colcon and install/
	$(ROS_BUILD_ENV) MAKEFLAGS=-j$(JOBS) $(BIN)/colcon --log-base log build --base-paths . msg_schemas \
	  --build-base build/colcon --install-base install --cmake-args $(ROS_CMAKE_ARGS)

clean:  ## remove build products (keeps .venv and results/)
	rm -rf build install log .pytest_cache .ruff_cache preference_advice_ros.egg-info

distclean: clean  ## also remove .venv
	rm -rf $(VENV)
