# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
#
# The layers, each built by its own folder:
#   plugin/core      pco_core, the algorithm (Eigen + nanoflann + OpenMP; no MeshLab, no Qt)
#   tests/core       its unit tests (ctest)
#   benchmarks/core  its speed benchmark
#   plugin           filter_pc_outlier, the MeshLab 2025.07 filter plugin over the core
# Configure with -DPCO_BUILD_PLUGIN=OFF to build and test the core without MeshLab. `pip wheel .`
# (scikit-build-core) builds the plugin alone and installs it into the package.
cmake_minimum_required(VERSION 3.18)
project(pymeshlab_ext LANGUAGES CXX)

option(PCO_BUILD_PLUGIN "Build the MeshLab filter plugin" ON)
option(PCO_BUILD_TESTS "Build the core's unit tests" ON)
option(PCO_BUILD_BENCHMARKS "Build the core's speed benchmark" ON)

set(CMAKE_CXX_STANDARD 14)  # MeshLab's own standard; the core's headers stay C++14
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

add_subdirectory(plugin/core)
if(PCO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/core)
endif()
if(PCO_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks/core)
endif()
if(PCO_BUILD_PLUGIN)
  add_subdirectory(plugin)
endif()
