// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 1's traversal (private): every point's k nearest neighbours, found once, handed to a
// visitor that computes from them whatever it needs. How neighbours are visited lives here; what
// is computed lives in the visitors (stage1.h) and the density models (density_models.h).
#pragma once

#include <algorithm>
#include <cstdint>

#include "detail.h"
#include "pco/knn_index.h"

namespace pco {
namespace detail {

// The traversal walks the points in blocks of consecutive positions and keeps a block's neighbour
// lists until every point's neighbours are measured, so one kNN search per point serves both the
// point's own statistic and its score; the few neighbours in later blocks are searched once more,
// early. A block holds about this many list entries (16 MB): at 1 M points and k = 50, 2^20
// entries searched 12 % of the points twice, 2^22 entries 6.7 %.
constexpr std::size_t kBlockEntries = std::size_t(1) << 22;

/// Points per block for \p n points of \p k neighbours each: kBlockEntries list entries, or 8 per
/// point (32 B) in smaller clouds; at least 1024 points.
inline std::size_t blockPoints(std::size_t n, int k) {
    return std::max<std::size_t>(1024, std::min(kBlockEntries, 8 * n) / static_cast<std::size_t>(k));
}

/// What a traversal computes, by position in the index. visit, measure and finish run on several
/// threads at once, each call for a different point, and write only to that point's slots.
class NeighbourVisitor {
public:
    virtual ~NeighbourVisitor() = default;
    /// Point \p s with its k nearest neighbours (positions, distances; sorted by distance).
    virtual void visit(std::size_t s, const std::uint32_t* positions, const double* dist) = 0;
    /// True when finish() reads its neighbours' statistics: those in later blocks are then measured early.
    virtual bool finishesFromNeighbours() const { return false; }
    /// False for the points that serve only as neighbours: they are measured when a visited point needs
    /// them, never visited nor finished.
    virtual bool wanted(std::size_t) const { return true; }
    /// Whether the statistic of point \p s is known yet.
    virtual bool measured(std::size_t) const { return true; }
    /// Point \p s of a later block (or not wanted), measured early from its k neighbours (positions, distances).
    virtual void measure(std::size_t, const std::uint32_t*, const double*) {}
    /// Point \p s again once all its neighbours are measured; \p scratch holds 2k + 2 doubles of this
    /// thread's own.
    virtual void finish(std::size_t, const std::uint32_t*, double*) {}
};

/// Visits every point of \p index with its \p k nearest neighbours, in the index's (Morton) order,
/// \p block_points at a time, on \p threads threads, advancing \p pass once per point (a
/// cancelled pass stops early: check it after). Each search is bounded by the thread's previous one
/// (kNearestBoundSq), which leaves its result unchanged.
void visitNeighbourBlocks(const KnnIndex& index, int k, std::size_t block_points, int threads, Progress& pass,
                          NeighbourVisitor& visitor);

}  // namespace detail
}  // namespace pco
