#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
# Builds the MeshLab 2025.07 GUI (double precision, nothing downloaded) from the same sources as the
# plugin, with the plugins a point-cloud cleaning workflow needs, and installs it under PREFIX
# (default build/meshlab-gui/install). About 5 minutes on 2 cores; skipped when already built.
set -euo pipefail
cd "$(dirname "$0")/.."

readonly BUILD_DIR="${MESHLAB_GUI_BUILD:-build/meshlab-gui}"
readonly PREFIX="${MESHLAB_GUI_PREFIX:-$PWD/$BUILD_DIR/install}"
# PLY/OBJ/STL/OFF… (io_base), XYZ/PTS (io_expe), TXT (io_txt); selection and its editing tool;
# normals for point sets and cleaning (filter_meshing, filter_clean, with ball pivoting);
# Screened Poisson; colour by quality (filter_colorproc); quality histogram (decorate_base).
readonly PLUGINS="meshlabplugins/io_base;meshlabplugins/io_expe;meshlabplugins/io_txt;\
meshlabplugins/filter_select;meshlabplugins/filter_meshing;meshlabplugins/filter_clean;\
meshlabplugins/filter_colorproc;meshlabplugins/filter_screened_poisson;meshlabplugins/decorate_base;\
meshlabplugins/edit_select"

if [[ -x "$PREFIX/bin/meshlab" && "$PREFIX/bin/meshlab" -nt plugin/build_meshlab_gui.sh ]]; then
    echo "build_meshlab_gui: $PREFIX/bin/meshlab is up to date" >&2
    exit 0
fi
src="$(bash plugin/fetch_meshlab_sources.sh)"
mkdir -p "$BUILD_DIR"
cmake -S "$src" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DMESHLAB_BUILD_WITH_DOUBLE_SCALAR=ON -DMESHLAB_ALLOW_OPTIONAL_EXTERNAL_LIBRARIES=OFF \
      -DMESHLAB_ALLOW_BUNDLED_SOURCE_GLEW=OFF "-DMESHLAB_PLUGINS=$PLUGINS" \
      -DCMAKE_INSTALL_PREFIX="$PREFIX" > "$BUILD_DIR/cmake.log" 2>&1 || { cat "$BUILD_DIR/cmake.log"; exit 1; }
cmake --build "$BUILD_DIR" > "$BUILD_DIR/build.log" 2>&1 || { tail -50 "$BUILD_DIR/build.log"; exit 1; }
cmake --install "$BUILD_DIR" > "$BUILD_DIR/install.log" 2>&1 || { cat "$BUILD_DIR/install.log"; exit 1; }
"$PREFIX/bin/meshlab" --version >&2 || true
touch "$PREFIX/bin/meshlab"
