// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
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

    /// The caller's point indices in Morton order. Visiting points in this order keeps successive
    /// queries close in space: all-points passes run several times faster than in input order.
    const std::vector<std::uint32_t>& spatialOrder() const;

    /// The \p k nearest neighbours of dataset point \p i, \p i itself excluded (a duplicate of
    /// \p i at distance 0 is a neighbour). Writes min(k, size−1) entries sorted by distance to
    /// \p indices and \p dist_sq (squared distances) and returns that count.
    /// \p scratch_indices / \p scratch_dist_sq must hold k + 1 entries.
    int neighborsOf(std::size_t i, int k, std::uint32_t* indices, double* dist_sq,
                    std::uint32_t* scratch_indices, double* scratch_dist_sq) const;

    /// neighborsOf for a point whose k-th neighbour distance is already known: searches only the
    /// ball of squared radius \p radius_sq (that distance squared, as neighborsOf returned it).
    /// Writes the k neighbours unsorted and returns k, or returns −1 when more than k points other
    /// than \p i lie in the ball (ties at its surface), which neighborsOf must then settle.
    /// \p indices / \p dist_sq must hold k + 1 entries.
    int neighborsWithin(std::size_t i, int k, double radius_sq, std::uint32_t* indices, double* dist_sq) const;

    /// The \p k nearest dataset points to an arbitrary query \p xyz; returns the count written.
    int query(const double* xyz, int k, std::uint32_t* indices, double* dist_sq) const;

private:
    struct Tree;
    std::unique_ptr<Tree> tree_;
};

}  // namespace pco
