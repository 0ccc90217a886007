// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 1 on a prebuilt index, keeping each point's nearest neighbours for later stages (private).
#pragma once

#include <cstdint>
#include <vector>

#include "pco/density_outliers.h"
#include "pco/knn_index.h"

namespace pco {
namespace detail {

struct Stage1Output {
    DensityResult density;
    /// The first `stored` neighbours of each point (n × stored, sorted by distance); a point with
    /// fewer neighbours than that (n − 1 < stored) has its row padded with its last neighbour.
    std::vector<std::uint32_t> neighbors;
    int stored = 0;
};

/// Validates \p params, then runs stage 1 over \p index (built on \p points), reporting progress
/// from 0 to \p progress_end percent. \p stored ≥ kGraphNeighbors neighbours are kept per point
/// (fewer if k is smaller).
Stage1Output runStage1(PointsView points, const DensityParams& params, const KnnIndex& index, int stored,
                       const ProgressFn& progress, int progress_end);

}  // namespace detail
}  // namespace pco
