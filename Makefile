# Two commands on a fresh clone: `make demo` and `make test`. Everything else is set-up they share.
PYTHON_BOOT ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
STAMP_DEPS := $(VENV)/.deps-installed
STAMP_PKG := $(VENV)/.package-installed
MSG_FILES := $(wildcard msg_defs/msg/*.msg msg_defs/cmake/*) msg_defs/CMakeLists.txt msg_defs/package.xml
# The ament_python package vehicle_dcc is ros/vehicle_dcc/ (its code and config/ are this directory's,
# through symlinks), so that this directory is not a package and colcon also finds msg_defs/ (README).
ROS_PKG := ros/vehicle_dcc
PKG_FILES := $(addprefix $(ROS_PKG)/,setup.py setup.cfg package.xml) $(wildcard config/*.yaml config/scenarios/*.yaml)

.PHONY: venv msgs test colcon-check demo bench clean help

help:
	@echo "make demo   set up .venv and run the HPS / M-PID / DCC comparison on the ROS 2 graph"
	@echo "make test   set up .venv and run the test suite"
	@echo "make bench  run the speed benchmarks, then say which speed targets are met or missed"
	@echo "make colcon-check  build this repository in a scratch colcon workspace and run nodes from it"
	@echo "make venv   only build the environment (.venv with ROS 2 Jazzy, messages, package)"

$(PY):
	$(PYTHON_BOOT) -m venv $(VENV)

$(STAMP_DEPS): requirements.txt | $(PY)
	$(PIP) install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

# build/ holds CMake trees (one has a generated setup.py): COLCON_IGNORE keeps a colcon workspace
# with this checkout under src/ from finding packages there.
build/msg_defs/.source-hash: $(MSG_FILES) tools/build_interfaces.py $(STAMP_DEPS)
	mkdir -p build && touch build/COLCON_IGNORE
	$(PY) tools/build_interfaces.py --build-dir build/msg_defs

msgs: build/msg_defs/.source-hash

$(STAMP_PKG): $(PKG_FILES) $(STAMP_DEPS) build/msg_defs/.source-hash
	$(PIP) install --quiet --disable-pip-version-check --no-deps --no-build-isolation --use-pep517 -e $(ROS_PKG)
	touch $@

venv: $(STAMP_PKG)

# Two pytest workers (pytest-xdist), one test file each at a time (--dist loadfile, so a module's shared
# graph run is made once): most of the suite's CPU is node processes starting, so one worker alone keeps
# ~1.2 of the 2 cores busy. Each worker claims its own ROS_DOMAIN_ID (test/conftest.py). TEST_WORKERS=0
# runs the suite in one process.
# tools/warm_kernels.py first: on a fresh clone it fills numba's disk cache in one process, so the first
# graphs' node processes load the kernels instead of each compiling them (a no-op when the cache is warm).
TEST_WORKERS ?= 2
test: venv
	$(PY) tools/warm_kernels.py
	$(VENV)/bin/python -m pytest -q test --ignore=test/colcon $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile)

# colcon build and --symlink-install of this repository in a scratch workspace, then plant_sim and the
# corners run from each install space (test/colcon; .ci/run calls it after make test).
colcon-check: venv
	$(VENV)/bin/python -m pytest -q test/colcon

# The built-in defaults are the recommended controllers; DEMO_PARAMS="--params config/paper_simulation.yaml"
# runs the paper's literal reading instead.
DEMO_PARAMS ?=
demo: venv
	rm -rf out/convex10  # the bags of an earlier demo: a recording never adds a run to an existing bag
	$(VENV)/bin/vehicle-dcc compare --engine ros --scenario convex10 $(DEMO_PARAMS) --record out/convex10 --plots out/plots --json out/compare_convex10.json

# Every benchmark of bench/ (minutes of CPU), then one line per speed target: met or missed, with the figure
# (bench/run_benchmarks.py; `$(PY) bench/run_benchmarks.py --targets-only` reads the published JSONs only).
bench: venv
	$(VENV)/bin/python bench/run_benchmarks.py

clean:
	rm -rf build out .pytest_cache
