// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "pco/types.h"

namespace pco {

/// Exact k-nearest-neighbour search over a fixed point set (a nanoflann kd-tree).
/// The index owns a copy of the points, stored in Morton (Z-curve) order so that nearby points
/// sit nearby in memory; indices in and out are always those of the caller's points.
/// Queries are const and thread-safe.
class KnnIndex {
public:
    /// Builds the tree over a copy of \p points. Throws std::invalid_argument on non-finite
    /// coordinates or more than 2^32 − 2 points.
    explicit KnnIndex(PointsView points);
    ~KnnIndex();
    KnnIndex(const KnnIndex&) = delete;
    KnnIndex& operator=(const KnnIndex&) = delete;

    std::size_t size() const;

    /// The caller's point indices in Morton order: position s of the index holds the caller's point
    /// spatialOrder()[s]. Visiting points in this order keeps successive queries close in space:
    /// all-points passes run several times faster than in input order.
    const std::vector<std::uint32_t>& spatialOrder() const;

    /// The index's copy of the points, by position (see spatialOrder()).
    PointsView orderedPoints() const;

    /// The \p k nearest neighbours of dataset point \p i, \p i itself excluded (a duplicate of
    /// \p i at distance 0 is a neighbour). Writes min(k, size−1) entries sorted by distance to
    /// \p indices and \p dist_sq (squared distances) and returns that count.
    /// \p scratch_indices / \p scratch_dist_sq must hold k + 1 entries.
    int neighborsOf(std::size_t i, int k, std::uint32_t* indices, double* dist_sq,
                    std::uint32_t* scratch_indices, double* scratch_dist_sq) const;

    /// neighborsOf in positions rather than the caller's indices, both in and out: passes that keep
    /// their per-point data by position read their neighbours' data from nearby memory.
    /// \p bound_sq, when known, is a squared radius around the point that holds at least k other
    /// points (see kNearestBoundSq); it prunes the search and leaves its result unchanged, up to
    /// which of several points tied at the k-th distance is returned.
    int neighborsOfPosition(std::size_t position, int k, std::uint32_t* positions, double* dist_sq,
                            std::uint32_t* scratch_positions, double* scratch_dist_sq,
                            double bound_sq = std::numeric_limits<double>::infinity()) const;

    /// The \p k nearest dataset points to an arbitrary query \p xyz; returns the count written.
    int query(const double* xyz, int k, std::uint32_t* indices, double* dist_sq) const;

private:
    struct Tree;
    std::unique_ptr<Tree> tree_;
};

/// A squared radius around a point \p p that holds at least k points other than \p p, from a point
/// \p q whose k-th nearest neighbour lies at squared distance \p q_kth_dist_sq (the triangle
/// inequality: q and its k neighbours lie within ‖p − q‖ + that distance), widened against rounding.
double kNearestBoundSq(const double* p, const double* q, double q_kth_dist_sq);

}  // namespace pco
