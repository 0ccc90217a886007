# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
add_executable(pco_core_bench core_bench.cpp)
target_link_libraries(pco_core_bench PRIVATE pco_core nanoflann::nanoflann)
