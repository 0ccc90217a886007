# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
#
# Two targets on one core:
#   pco_core           the algorithm (Eigen + nanoflann + OpenMP; no MeshLab, no Qt), with ctest tests
#   filter_pc_outlier  the MeshLab 2025.07 filter plugin, for pymeshlab 2025.7 and the MeshLab GUI
# Configure with -DPCO_BUILD_PLUGIN=OFF to build and test the core without MeshLab.
cmake_minimum_required(VERSION 3.18)
project(pymeshlab_ext_plugin LANGUAGES CXX)

option(PCO_BUILD_PLUGIN "Build the MeshLab filter plugin (needs MESHLAB_SRC and PYMESHLAB_LIB_DIR)" ON)
option(PCO_BUILD_TESTS "Build the core's unit tests" ON)
option(PCO_BUILD_BENCHMARKS "Build the core's speed benchmark (benchmarks/core)" ON)
set(MESHLAB_SRC "" CACHE PATH "MeshLab 2025.07 source tree (from fetch_meshlab_sources.sh)")
set(PYMESHLAB_LIB_DIR "" CACHE PATH "pymeshlab's lib/ folder, holding libmeshlab-common.so")
set(MESHLAB_SCALAR "double" CACHE STRING "Scalar type of the MeshLab to serve: double (pymeshlab, official releases) or float")
set_property(CACHE MESHLAB_SCALAR PROPERTY STRINGS double float)

set(CMAKE_CXX_STANDARD 14)  # MeshLab's own standard; the core's headers stay C++14
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nanoflann 1.4 REQUIRED)
# The kd-tree code uses nanoflann 1.4's SearchParams and its worstDist() contract; 1.5 renamed the
# one and 1.7 changed the other. Debian 12 ships 1.4.2.
if(nanoflann_VERSION VERSION_GREATER_EQUAL 1.5)
  message(FATAL_ERROR "nanoflann ${nanoflann_VERSION} found; this code needs 1.4.x (Debian 12's libnanoflann-dev)")
endif()

add_library(pco_core STATIC
  core/src/knn_index.cpp
  core/src/density_outliers.cpp
  core/src/plane_projection.cpp
  core/src/two_stage.cpp)
target_include_directories(pco_core PUBLIC core/include)
target_link_libraries(pco_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE nanoflann::nanoflann)
target_compile_options(pco_core PRIVATE -Wall -Wextra)

if(PCO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../tests/core ${CMAKE_BINARY_DIR}/tests/core)
endif()

if(PCO_BUILD_BENCHMARKS)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../benchmarks/core ${CMAKE_BINARY_DIR}/benchmarks/core)
endif()

if(PCO_BUILD_PLUGIN)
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
endif()
