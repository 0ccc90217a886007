# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
# pco_core: the two-stage method on plain arrays. Knows nothing of MeshLab or Qt.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(nanoflann 1.4 REQUIRED)
# The kd-tree code uses nanoflann 1.4's SearchParams and its worstDist() contract; 1.5 renamed the
# one and 1.7 changed the other. Debian 12 ships 1.4.2.
if(nanoflann_VERSION VERSION_GREATER_EQUAL 1.5)
  message(FATAL_ERROR "nanoflann ${nanoflann_VERSION} found; this code needs 1.4.x (Debian 12's libnanoflann-dev)")
endif()
# Visible to the core's tests and benchmark too, which compare with bare nanoflann searches.
set_target_properties(nanoflann::nanoflann PROPERTIES IMPORTED_GLOBAL TRUE)

add_library(pco_core STATIC
  src/knn_index.cpp
  src/neighbour_blocks.cpp
  src/density_models.cpp
  src/density_outliers.cpp
  src/viewpoint_estimate.cpp
  src/plane_fit.cpp
  src/plane_projection.cpp
  src/two_stage.cpp)
target_include_directories(pco_core PUBLIC include)
target_link_libraries(pco_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE nanoflann::nanoflann)
target_compile_options(pco_core PRIVATE -Wall -Wextra)

# The core's private headers, for white-box tests of its internals.
add_library(pco_core_internals INTERFACE)
target_include_directories(pco_core_internals INTERFACE src)
target_link_libraries(pco_core_internals INTERFACE pco_core nanoflann::nanoflann)
