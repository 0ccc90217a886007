# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
find_package(GTest REQUIRED)
add_executable(pco_core_tests
  test_knn_index.cpp test_density_outliers.cpp test_plane_projection.cpp test_two_stage.cpp
  test_stage1_blocks.cpp test_windows.cpp test_viewpoint_estimate.cpp test_neighbour_surfaces.cpp)
# test_stage1_blocks.cpp and test_neighbour_surfaces.cpp check private parts of the core
target_link_libraries(pco_core_tests PRIVATE pco_core_internals GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(pco_core_tests)
