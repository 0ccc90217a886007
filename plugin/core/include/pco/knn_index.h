// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "pco/types.h"

namespace pco {

/// Exact k-nearest-neighbour search over a fixed point set (a nanoflann kd-tree).
/// The index owns a copy of the points. Queries are const and thread-safe.
class KnnIndex {
public:
    /// Builds the tree over a copy of \p points. Throws std::invalid_argument on non-finite
    /// coordinates or more than 2^32 − 1 points.
    explicit KnnIndex(PointsView points);
    ~KnnIndex();
    KnnIndex(const KnnIndex&) = delete;
    KnnIndex& operator=(const KnnIndex&) = delete;

    std::size_t size() const;

    /// The \p k nearest neighbours of dataset point \p i, \p i itself excluded (a duplicate of
    /// \p i at distance 0 is a neighbour). Writes min(k, size−1) entries sorted by distance to
    /// \p indices and \p dist_sq (squared distances) and returns that count.
    /// \p scratch_indices / \p scratch_dist_sq must hold k + 1 entries.
    int neighborsOf(std::size_t i, int k, std::uint32_t* indices, double* dist_sq,
                    std::uint32_t* scratch_indices, double* scratch_dist_sq) const;

    /// The \p k nearest dataset points to an arbitrary query \p xyz; returns the count written.
    int query(const double* xyz, int k, std::uint32_t* indices, double* dist_sq) const;

private:
    struct Tree;
    std::unique_ptr<Tree> tree_;
};

}  // namespace pco
