# The suite's entry points. `make test` and `make demo` set everything up on a fresh machine:
# they create .venv from requirements.txt when it is missing, build ros_ws with colcon, and run.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed
INSTALL_STAMP := ros_ws/install/.built
SRC := $(shell find src -type f -not -path '*/__pycache__/*')
RUN := source scripts/ros_env.sh &&

.PHONY: all venv build lint test test-core demo view docs docs-view bench clean distclean

all: build

venv: $(STAMP)
$(STAMP): requirements.txt
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements.txt
	@touch $(STAMP)

build: $(INSTALL_STAMP)
$(INSTALL_STAMP): $(STAMP) $(SRC)
	cd ros_ws && ../$(VENV)/bin/colcon build --event-handlers console_cohesion- summary+
	$(RUN) python scripts/warm_kernels.py
	@touch $(INSTALL_STAMP)

# Style and types: ruff (line length 99, as ament_flake8; pyflakes, import order, formatting)
# over the whole tree and mypy over the ROS-free core.
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy --config-file mypy.ini src/manipulator_kinematics/manipulator_kinematics

# The whole suite: the lint gate, core tests, nodes over real DDS (shared memory only), bag replay.
# A test over DDS that fails is run again, twice at most, after 2 s (pytest-rerunfailures): on a
# shared 2-core machine a node's start can take 10-20 s; a failure that repeats fails the run.
# -rfER: the summary names every failed, erroring and rerun test.
test: build lint
	$(RUN) python -m pytest test --reruns 2 --reruns-delay 2 -rfER

# Core tests only (no rclpy).
test-core: build
	$(RUN) python -m pytest test/core

demo: build
	$(RUN) python scripts/demo.py

# The simulated arm, the nodes and the browser view (arm_view prints its URL); Ctrl-C stops all.
view: build
	$(RUN) manipulator_bringup ur5e --sim --view

# Figures of the docs that need a running system (never made by `make test`).
docs: docs-view

# docs/view.png: arm_view in headless Chromium (scripts/view_screenshot.py).
docs-view: build
	$(RUN) python scripts/view_screenshot.py --out docs/view.png

bench: build
	$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r bench/requirements.txt
	$(RUN) python bench/run_all.py

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log

distclean: clean
	rm -rf $(VENV)
