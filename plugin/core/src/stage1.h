// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 1 on a prebuilt index, keeping each point's nearest neighbours for later stages (private).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "pco/density_outliers.h"
#include "neighbour_blocks.h"
#include "pco/knn_index.h"

namespace pco {
namespace detail {

/// Everything here is by position in the index (KnnIndex::spatialOrder()), not by caller index.
struct Stage1Output {
    DensityResult density;
    /// The first `stored` neighbours of each point (n × stored, sorted by distance).
    std::vector<std::uint32_t> neighbors;
    int stored = 0;
    double threshold = 1.0;  ///< the δ applied: the one requested, else automaticThreshold
};

/// Runs stage 1 (parameters already validated) over \p index with the δ \p threshold (0: automatic; small
/// groups attach to the points it keeps), reporting progress from \p progress_begin to \p progress_end percent. \p stored ≥ kGraphNeighbors neighbours are kept per point (fewer if
/// k is smaller). \p block_points overrides blockPoints(n, k) (the tests' way to cross blocks). \p margin
/// and \p role, when not null, are PointsView's, in the caller's order: the result then says which
/// points are exact, and neighbour-only points are only measured as neighbours.
Stage1Output runStage1(const DensityParams& params, const KnnIndex& index, int stored, double threshold,
                       const ProgressFn& progress, int progress_begin, int progress_end,
                       const double* margin = nullptr, const std::uint8_t* role = nullptr,
                       std::size_t block_points = 0);

/// \p by_position reordered to the caller's indices.
template <class T>
std::vector<T> toCallerOrder(const std::vector<T>& by_position, const KnnIndex& index) {
    const std::vector<std::uint32_t>& order = index.spatialOrder();
    std::vector<T> out(by_position.size());
    for (std::size_t s = 0; s < by_position.size(); ++s) out[order[s]] = by_position[s];
    return out;
}

/// Stage 1's per-point results reordered to the caller's indices.
inline DensityResult toCallerOrder(const DensityResult& by_position, const KnnIndex& index) {
    return {toCallerOrder(by_position.probability, index), toCallerOrder(by_position.detached, index),
            toCallerOrder(by_position.veil, index), by_position.angular_step,
            toCallerOrder(by_position.structure, index), toCallerOrder(by_position.among_strays, index),
            by_position.largest_component,
            toCallerOrder(by_position.pro_exact, index), toCallerOrder(by_position.group_exact, index),
            toCallerOrder(by_position.reach, index), by_position.viewpoint_estimate};
}

}  // namespace detail
}  // namespace pco
