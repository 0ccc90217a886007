// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// The scores of stage 1 (private): each reading of d̄ in Eq 2 is a DensityModel. A new score (LoOP,
// SOR, ...) is a new model; the traversal that feeds it (neighbour_blocks.h) stays as it is.
#pragma once

#include <memory>
#include <vector>

#include <cstdint>

#include "pco/types.h"

namespace pco {
namespace detail {

/// Turns a point's neighbour distances into pro = 1 − LD.
class DensityModel {
public:
    virtual ~DensityModel() = default;
    /// The point's own statistic, from its k sorted neighbour distances (≥ 0).
    virtual double statistic(const double* dist, int k) const = 0;
    /// True when the score reads the statistics of the point's k neighbours.
    virtual bool fromNeighbours() const { return false; }
    /// True when the score needs a value over the whole cloud first: a sweep of statistics, then reduce().
    virtual bool reducesOverCloud() const { return false; }
    virtual void reduce(const std::vector<double>&) {}
    /// How many of the nearest neighbours the point's own statistic reads.
    virtual int measuredFrom(int k) const { return k; }
    /// How many of the nearest neighbours Eq 2 averages over.
    virtual int counted(int k) const { return k; }
    /// pro from the distances to the counted(k) nearest neighbours, the point's own statistic and, when
    /// fromNeighbours(), its k neighbours' statistics (which it may reorder; else null).
    virtual double probability(const double* dist, int k, double own, double* around) const = 0;
    /// How many of its densest neighbours a point that scores pro ≥ kDenseSurfaceCandidate is checked
    /// against (onDenseSurface); 0: no check. Those neighbours' largest spacing is denseScale(around, k).
    virtual int denseNeighbours(int) const { return 0; }
    virtual double denseScale(double*, int) const { return 0.0; }
};

/// The model of \p scale (see DensityScale).
std::unique_ptr<DensityModel> makeDensityModel(DensityScale scale);

/// Mean distance to the kSpacingNeighbors nearest of the sorted \p dist.
double nearestSpacing(const double* dist, int k);

/// True when point \p s lies on the flat surface of the \p count points \p dense, its densest
/// neighbours, whose spacing is at most \p scale: their surface variation is at most
/// kDenseSurfaceFlatness and s lies within kDenseSurfaceSigmas of their spread off their plane, plus
/// kDenseSurfaceSlack × scale, of it. Such a point is a sparse part of that surface (a density
/// gradient), not a stray above it.
bool onDenseSurface(PointsView points, std::size_t s, const std::uint32_t* dense, int count, double scale);

/// 1 − LD (Eq 2–3) over \p count distances. A zero scale makes every non-zero distance infinitely far.
double probabilityFromDistances(const double* dist, int count, double scale);

}  // namespace detail
}  // namespace pco
