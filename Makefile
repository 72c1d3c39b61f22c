# lv_aeroelastic: everything a fresh machine needs, from the package registries.
#   make demo   the main job: flight_replay -> aeroelastic_node over DDS, recorded, plotted
#   make test   the whole test suite (make test-core ... test-ros: one layer's)
#   make hil    flight software in lockstep: rate loop without and with a bending notch
#   make ascent the whole first-stage ascent in lockstep: the notch fixed, then scheduled
#   make bench  benchmarks (reported, not asserted; writes docs/benchmarks.md)
#   make docs   the generated documentation: docs/parameters.md and docs/vehicle_run.png
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
EDITABLE := $(VENV)/.editable-stamp
COMMAND := $(VENV)/bin/lv_aeroelastic

# The venv is the ament prefix of ROS 2 Jazzy (PyPI ros-jazzy-* wheels).
export AMENT_PREFIX_PATH := $(abspath $(VENV))
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# empty, so Python keeps .pyc files (in __pycache__ beside the sources, gitignored, where numba
# keeps its kernels too): the suite starts hundreds of processes that import the package
export PYTHONDONTWRITEBYTECODE :=
# the source tree is importable as is; `colcon build` installs it the ROS way
export PYTHONPATH := $(CURDIR)$(if $(PYTHONPATH),:$(PYTHONPATH))

.PHONY: all venv demo hil ascent test bench docs pictures lint clean

all: test

# uv installs the pinned requirements from PyPI, as pip would, in a third of pip's time on a
# fresh machine (it fetches in parallel). The numba kernels compile while the rest is fetched:
# first the five packages they import, pinned as requirements.txt pins them. The engines'
# (9 s cold) are waited for; the sweeps' (a minute) go on in the background past the install,
# and whatever needs them first waits for that compile and loads it (core/kernel_cache.py's
# lock) rather than compiling them a second time.
UV_VERSION := 0.13.8
KERNEL_PACKAGES := $(shell grep -E '^(numpy|numba|PyYAML|scipy|pyarrow)==' requirements.txt)
INSTALL := $(VENV)/bin/uv pip install -q --python $(PY)
$(STAMP): requirements.txt setup.py setup.cfg package.xml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --disable-pip-version-check -q uv==$(UV_VERSION)
	$(INSTALL) --compile-bytecode $(KERNEL_PACKAGES)
	$(PY) -m lv_aeroelastic.sweep.warm sweeps > $(VENV)/warm-sweeps.log 2>&1 &
	$(PY) -m lv_aeroelastic.sweep.warm engine > $(VENV)/warm.log 2>&1 & warm=$$!; \
	$(INSTALL) --compile-bytecode -r requirements.txt; status=$$?; \
	wait $$warm || { echo 'compiling the kernels failed (the first run will):'; \
	                 cat $(VENV)/warm.log; }; \
	exit $$status
	touch $(VENV)/COLCON_IGNORE $@

# The offline tool as a command: an editable install of this checkout (PEP 660), whose console
# scripts land in $(VENV)/bin (setup.cfg's [develop] script_dir is colcon's layout, for
# `ros2 run`, and only pip's legacy `setup.py develop` would follow it).
# Then every numba kernel is compiled into its disk cache once, so no first run waits for it.
$(EDITABLE): $(STAMP)
	$(INSTALL) --no-deps -e .
	touch $@

$(COMMAND): $(EDITABLE)
	$(PY) -m lv_aeroelastic.sweep.warm
	touch $@

venv: $(COMMAND)

# make demo VEHICLE=config/vehicles/two_mode_example.yaml flies a vehicle file instead;
# make demo HOLD=1 waits for Enter before the flight and keeps the live view up until Ctrl-C
demo: $(COMMAND)
	$(PY) tools/demo.py --out out $(if $(VEHICLE),--vehicle $(VEHICLE)) $(if $(HOLD),--hold)

# the flight software closes the loop: lockstep runs without and with a bending notch
hil: $(COMMAND)
	$(PY) tools/hil.py --out out

ascent: $(COMMAND)
	$(PY) tools/ascent.py --out out

# The test files run side by side in TEST_WORKERS processes (pytest-xdist; a file's tests in
# one, with its module fixtures). Each worker holds a DDS domain of its own (test/conftest.py).
# 3 on 2 cores: much of the suite waits on nodes running in real time, so a third process
# keeps both cores busy. The flood tests (ALONE) measure a node's rate against itself flooded
# by a publisher that takes a core: they run first, by themselves, since beside three other
# processes a 15 kHz flood left the node 0.45 of its rate in one fresh run of five.
TEST_WORKERS ?= 3
PYTEST := $(PY) -m pytest -q -p no:cacheprovider -n $(TEST_WORKERS) --dist loadfile
ALONE := test/test_node_input_floods.py

# The engines' kernels are compiled first (during the install): every node of an engine
# vehicle loads them, and the nodes' tests start at once. The sweeps' compile, started by the
# install, may still run when the suite starts; `warm sweeps` here waits for it (or compiles
# them, on a venv made before), at the lowest priority (nice 19): the nodes' tests, which come
# first (test/suite_layers.py's order), wait on DDS and the wall clock more than they compute,
# and a compile that took their core stalled a node past its input samples. The tests that
# need the sweeps' kernels (the sweeps', the core's batch tests) run minutes later.
test: $(EDITABLE)
	$(PY) -m lv_aeroelastic.sweep.warm engine
	nice -n 19 $(PY) -m lv_aeroelastic.sweep.warm sweeps > $(VENV)/warm.log 2>&1 & warm=$$!; \
	$(PY) -m pytest -q -p no:cacheprovider $(ALONE); alone=$$?; \
	$(PYTEST) --ignore=$(ALONE) test; status=$$?; \
	wait $$warm || { echo 'make test: compiling the kernels failed:'; cat $(VENV)/warm.log; }; \
	[ $$alone -eq 0 ] && exit $$status || exit $$alone

# one layer's tests (test/suite_layers.py): make test-core, test-storage, test-sweep,
# test-cli, test-ros, test-lint
test-%: $(COMMAND)
	$(PYTEST) -m $* test

bench: $(COMMAND)
	$(PY) tools/bench.py

# pages generated from the code (test/test_docs.py checks the committed ones are current)
docs: $(COMMAND) pictures
	$(PY) tools/docs.py

# the documentation's pictures, redrawn by the commands the documents name
pictures: $(COMMAND)
	$(PY) tools/pictures.py

lint: $(COMMAND)
	$(PY) -m pytest -q -p no:cacheprovider test/test_flake8.py test/test_pep257.py test/test_copyright.py

clean:
	rm -rf $(VENV) out build install log *.egg-info
