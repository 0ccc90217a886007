# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
# filter_pc_outlier: the MeshLab 2025.07 filter plugin, a thin adapter over pco_core, for pymeshlab
# 2025.7 and the MeshLab GUI. MeshLab's sources come from fetch_meshlab_sources.sh and
# libmeshlab-common.so from the pymeshlab of the Python that configures, unless given.
set(MESHLAB_SRC "" CACHE PATH "MeshLab 2025.07 source tree (default: what fetch_meshlab_sources.sh gives)")
set(PYMESHLAB_LIB_DIR "" CACHE PATH "pymeshlab's lib/ folder, holding libmeshlab-common.so (default: the Python's)")
set(MESHLAB_SCALAR "double" CACHE STRING "Scalar type of the MeshLab to serve: double (pymeshlab, official releases) or float")
set_property(CACHE MESHLAB_SCALAR PROPERTY STRINGS double float)

if(NOT MESHLAB_SRC)
  execute_process(COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/fetch_meshlab_sources.sh"
                  OUTPUT_VARIABLE fetched OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE failed)
  if(failed)
    message(FATAL_ERROR "fetch_meshlab_sources.sh failed; set MESHLAB_SRC to a MeshLab 2025.07 source tree")
  endif()
  set(MESHLAB_SRC "${fetched}" CACHE PATH "MeshLab 2025.07 source tree" FORCE)
endif()
if(NOT PYMESHLAB_LIB_DIR)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c
                  "import os, pymeshlab; print(os.path.join(os.path.dirname(pymeshlab.__file__), 'lib'))"
                  OUTPUT_VARIABLE found OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE failed)
  if(failed)
    message(FATAL_ERROR "${Python3_EXECUTABLE} cannot import pymeshlab; install pymeshlab==2025.7.post1 or set PYMESHLAB_LIB_DIR")
  endif()
  set(PYMESHLAB_LIB_DIR "${found}" CACHE PATH "pymeshlab's lib/ folder" FORCE)
endif()

if(NOT EXISTS "${MESHLAB_SRC}/src/common/plugins/interfaces/filter_plugin.h")
  message(FATAL_ERROR "MESHLAB_SRC='${MESHLAB_SRC}' is not a MeshLab source tree; run fetch_meshlab_sources.sh")
endif()
if(NOT EXISTS "${PYMESHLAB_LIB_DIR}/libmeshlab-common.so")
  message(FATAL_ERROR "PYMESHLAB_LIB_DIR='${PYMESHLAB_LIB_DIR}' holds no libmeshlab-common.so")
endif()
file(READ "${MESHLAB_SRC}/ML_VERSION" MESHLAB_VERSION)
string(STRIP "${MESHLAB_VERSION}" MESHLAB_VERSION)
if(MESHLAB_SCALAR STREQUAL "double")
  set(MESHLAB_VERSION "${MESHLAB_VERSION}d")
endif()
message(STATUS "Plugin for MeshLab ${MESHLAB_VERSION} (${MESHLAB_SCALAR})")

find_package(Qt5 5.15 REQUIRED COMPONENTS Core Gui Widgets OpenGL Xml)
add_library(meshlab_common SHARED IMPORTED)
set_target_properties(meshlab_common PROPERTIES IMPORTED_LOCATION "${PYMESHLAB_LIB_DIR}/libmeshlab-common.so")

add_library(filter_pc_outlier MODULE filter_pc_outlier.cpp filter_pc_outlier.h mesh_bridge.cpp mesh_bridge.h)
# No RPATH: the plugin resolves Qt and libgomp by SONAME to the copies its host already loaded.
set_target_properties(filter_pc_outlier PROPERTIES AUTOMOC ON SKIP_BUILD_RPATH ON)
target_include_directories(filter_pc_outlier PRIVATE "${MESHLAB_SRC}/src" "${MESHLAB_SRC}/src/vcglib")
target_compile_definitions(filter_pc_outlier PRIVATE
  MESHLAB_SCALAR=${MESHLAB_SCALAR} MESHLAB_VERSION=${MESHLAB_VERSION})
target_link_libraries(filter_pc_outlier PRIVATE pco_core meshlab_common
  Qt5::Core Qt5::Gui Qt5::Widgets Qt5::OpenGL Qt5::Xml)
# The plugin's Qt and libgomp resolve at run time to the copies its host already loaded.
target_link_options(filter_pc_outlier PRIVATE "-Wl,-rpath-link,${PYMESHLAB_LIB_DIR}")

# Where pymeshlab_ext and the tests look for it.
set_target_properties(filter_pc_outlier PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
if(SKBUILD)  # pip install . / pip wheel .
  install(TARGETS filter_pc_outlier LIBRARY DESTINATION pymeshlab_ext/lib)
endif()
