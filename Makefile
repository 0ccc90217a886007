# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
#
#   make demo   set everything up, then clean a sample scan and print what each stage did
#   make test   set everything up, then run every test (C++ core with ctest, Python, the built
#               wheel in a fresh venv, and the MeshLab GUI under Xvfb with pytest)
#   make gui    build the MeshLab 2025.07 GUI here, install the plugin in it, open a sample scan
#   make screenshots  rerun the GUI test, writing the committed screenshots/ (tests write under build/)
# Everything lands in .venv/ and build/; MeshLab's sources are cached in ~/.cache/pymeshlab_ext.

PYTHON_SYSTEM ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BUILD := build
PLUGIN_SO := pymeshlab_ext/lib/libfilter_pc_outlier.so
DEMO_INPUT := sample_meshes/bunny_noisy.ply

GUI_PACKAGES := xvfb xauth xdotool imagemagick x11-utils x11-xkb-utils xkb-data libgl1-mesa-dri \
                fonts-dejavu-core libxkbcommon-x11-0 libxcb-xinerama0
MESHLAB_GUI := build/meshlab-gui/install/bin/meshlab

.PHONY: all setup system-packages gui-packages venv build gui-build gui demo test test-core test-python test-gui \
        test-packaging screenshots clean

all: build

system-packages:
	bash plugin/install_system_packages.sh

gui-packages:
	bash plugin/install_system_packages.sh $(GUI_PACKAGES)

$(VENV)/.installed: pyproject.toml requirements.lock | system-packages
	$(PYTHON_SYSTEM) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.lock
	$(PY) -m pip install -q --no-deps --no-build-isolation -Cwheel.cmake=false -e .  # Python only: `make build` builds the plugin
	touch $@

venv: $(VENV)/.installed

# CMake fetches MeshLab's sources (plugin/fetch_meshlab_sources.sh) and finds pymeshlab in the venv.
build: venv
	@set -e; mkdir -p $(BUILD); \
	cmake -S . -B $(BUILD)/plugin -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=$(CURDIR)/$(PY) \
	      > $(BUILD)/cmake.log 2>&1 || { cat $(BUILD)/cmake.log; exit 1; }; \
	cmake --build $(BUILD)/plugin; \
	mkdir -p pymeshlab_ext/lib; \
	cp $(BUILD)/plugin/libfilter_pc_outlier.so $(PLUGIN_SO).tmp && mv $(PLUGIN_SO).tmp $(PLUGIN_SO)

setup: build

demo: build
	rm -rf $(BUILD)/demo
	$(PY) -m pymeshlab_ext clean $(DEMO_INPUT) -o $(BUILD)/demo

test-core: build
	cd $(BUILD)/plugin && ctest --output-on-failure

test-python: build
	$(PY) -m pytest -q tests/python

gui-build: build gui-packages
	bash plugin/build_meshlab_gui.sh
	cp $(PLUGIN_SO) build/meshlab-gui/install/lib/meshlab/plugins/

gui: gui-build
	$(MESHLAB_GUI) $(DEMO_INPUT)

test-gui: gui-build
	$(PY) -m pytest -q tests/gui

test-packaging: venv
	$(PY) -m pytest -q tests/packaging

screenshots: gui-build
	PCO_SCREENSHOTS=$(CURDIR)/screenshots $(PY) -m pytest -q tests/gui

# Tests write only under build/: the tracked files must be as they were before (checked in a git checkout).
TREE_STATE = { git status --porcelain; git diff; } 2>/dev/null | sha1sum
test:
	@mkdir -p $(BUILD); $(TREE_STATE) > $(BUILD)/tree-before
	$(MAKE) test-core test-python test-packaging test-gui
	@$(TREE_STATE) | cmp -s - $(BUILD)/tree-before || { echo "the tests changed files of the repository:"; \
	    git status --short; exit 1; }

clean:
	rm -rf $(BUILD) pymeshlab_ext/lib
