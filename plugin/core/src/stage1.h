// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 1 on a prebuilt index, keeping each point's nearest neighbours for later stages (private).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "pco/density_outliers.h"
#include "pco/knn_index.h"

namespace pco {
namespace detail {

// Stage 1 walks the points in blocks of consecutive positions and keeps a block's neighbour lists
// until its points' LD is known, so one kNN search per point serves both Eq 1 and Eq 2; the few
// neighbours in later blocks are searched once more, early. A block holds about this many list
// entries (16 MB): at 1 M points and k = 50, 2^20 entries searched 12 % of the points twice,
// 2^22 entries 6.7 %.
constexpr std::size_t kBlockEntries = std::size_t(1) << 22;

/// Points per block for \p n points of \p k neighbours each: kBlockEntries list entries, or 8 per
/// point (32 B) in smaller clouds; at least 1024 points.
inline std::size_t blockPoints(std::size_t n, int k) {
    return std::max<std::size_t>(1024, std::min(kBlockEntries, 8 * n) / static_cast<std::size_t>(k));
}

/// Everything here is by position in the index (KnnIndex::spatialOrder()), not by caller index.
struct Stage1Output {
    DensityResult density;
    /// The first `stored` neighbours of each point (n × stored, sorted by distance).
    std::vector<std::uint32_t> neighbors;
    int stored = 0;
};

/// Runs stage 1 (parameters already validated) over \p index, reporting progress from
/// \p progress_begin to \p progress_end percent. \p stored ≥ kGraphNeighbors neighbours are kept per point (fewer if
/// k is smaller). \p block_points overrides blockPoints(n, k) (the tests' way to cross blocks).
Stage1Output runStage1(const DensityParams& params, const KnnIndex& index, int stored, const ProgressFn& progress,
                       int progress_begin, int progress_end, std::size_t block_points = 0);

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
            toCallerOrder(by_position.veil, index), by_position.angular_step};
}

}  // namespace detail
}  // namespace pco
