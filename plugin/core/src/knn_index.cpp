// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/knn_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <nanoflann.hpp>

namespace pco {

namespace {

struct PointStore {
    std::vector<double> xyz;

    std::size_t kdtree_get_point_count() const { return xyz.size() / 3; }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const { return xyz[3 * i + dim]; }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const { return false; }
};

using Tree3 = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointStore>,
                                                  PointStore, 3, std::uint32_t>;
// Queries dominate (n of them, each k ≈ 50): nanoflann's README suggests larger leaves then;
// 20 measured best with Morton-ordered points (benchmarks/RESULTS.md).
constexpr std::size_t kLeafMaxSize = 20;

/// The 21 low bits of x spread out to every third bit.
std::uint64_t spreadBits(std::uint64_t x) {
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffULL;
    x = (x | x << 16) & 0x1f0000ff0000ffULL;
    x = (x | x << 8) & 0x100f00f00f00f00fULL;
    x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
}

std::vector<std::uint32_t> mortonOrder(PointsView points) {
    double lo[3], hi[3];
    for (int d = 0; d < 3; ++d) {
        lo[d] = std::numeric_limits<double>::max();
        hi[d] = std::numeric_limits<double>::lowest();
    }
    for (std::size_t i = 0; i < points.size; ++i)
        for (int d = 0; d < 3; ++d) {
            lo[d] = std::min(lo[d], points.point(i)[d]);
            hi[d] = std::max(hi[d], points.point(i)[d]);
        }
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keys(points.size);
    for (std::size_t i = 0; i < points.size; ++i) {
        std::uint64_t code = 0;
        for (int d = 0; d < 3; ++d) {
            const double extent = hi[d] - lo[d];
            const double unit = extent > 0 ? (points.point(i)[d] - lo[d]) / extent : 0.0;
            code |= spreadBits(static_cast<std::uint64_t>(unit * 2097151.0)) << d;
        }
        keys[i] = {code, static_cast<std::uint32_t>(i)};
    }
    std::sort(keys.begin(), keys.end());
    std::vector<std::uint32_t> order(points.size);
    for (std::size_t i = 0; i < points.size; ++i) order[i] = keys[i].second;
    return order;
}

/// nanoflann's k-nearest result set, told in advance a squared radius that holds the k nearest: the
/// search then prunes from its first leaf on, rather than once k candidates are in.
class BoundedKnnResult : public nanoflann::KNNResultSet<double, std::uint32_t> {
public:
    BoundedKnnResult(std::size_t capacity, double bound_sq, std::uint32_t* indices, double* dist_sq)
        : KNNResultSet(capacity), bound_sq_(bound_sq) {
        init(indices, dist_sq);
    }
    // Hides the base's: nanoflann's search is a template on the result set's type.
    double worstDist() const { return full() ? KNNResultSet::worstDist() : bound_sq_; }

private:
    double bound_sq_;
};

}  // namespace

struct KnnIndex::Tree {
    PointStore store;                   // the points, in Morton order
    std::vector<std::uint32_t> order;   // store position -> caller's index
    std::vector<std::uint32_t> slot;    // caller's index -> store position
    std::unique_ptr<Tree3> index;
};

KnnIndex::KnnIndex(PointsView points) : tree_(new Tree) {
    if (points.size >= std::numeric_limits<std::uint32_t>::max())
        throw std::invalid_argument("KnnIndex: at most 2^32 - 2 points are supported");
    std::size_t non_finite = 0;
    for (std::size_t i = 0; i < 3 * points.size; ++i)
        if (!std::isfinite(points.data[i])) ++non_finite;
    if (non_finite)
        throw std::invalid_argument("KnnIndex: " + std::to_string(non_finite) +
                                    " coordinates are NaN or infinite; remove those points first");
    tree_->order = mortonOrder(points);
    tree_->slot.resize(points.size);
    tree_->store.xyz.resize(3 * points.size);
    for (std::size_t s = 0; s < points.size; ++s) {
        tree_->slot[tree_->order[s]] = static_cast<std::uint32_t>(s);
        std::copy(points.point(tree_->order[s]), points.point(tree_->order[s]) + 3, &tree_->store.xyz[3 * s]);
    }
    tree_->index.reset(new Tree3(3, tree_->store, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafMaxSize)));
}

KnnIndex::~KnnIndex() = default;

std::size_t KnnIndex::size() const { return tree_->store.kdtree_get_point_count(); }

const std::vector<std::uint32_t>& KnnIndex::spatialOrder() const { return tree_->order; }

int KnnIndex::query(const double* xyz, int k, std::uint32_t* indices, double* dist_sq) const {
    if (k <= 0 || size() == 0) return 0;
    const int found = static_cast<int>(tree_->index->knnSearch(xyz, static_cast<std::size_t>(k), indices, dist_sq));
    for (int j = 0; j < found; ++j) indices[j] = tree_->order[indices[j]];
    return found;
}

PointsView KnnIndex::orderedPoints() const { return {tree_->store.xyz.data(), size()}; }

int KnnIndex::neighborsOf(std::size_t i, int k, std::uint32_t* indices, double* dist_sq,
                          std::uint32_t* scratch_indices, double* scratch_dist_sq) const {
    const int found = neighborsOfPosition(tree_->slot[i], k, indices, dist_sq, scratch_indices, scratch_dist_sq);
    for (int j = 0; j < found; ++j) indices[j] = tree_->order[indices[j]];
    return found;
}

int KnnIndex::neighborsOfPosition(std::size_t position, int k, std::uint32_t* positions, double* dist_sq,
                                  std::uint32_t* scratch_positions, double* scratch_dist_sq, double bound_sq) const {
    if (k <= 0 || size() == 0) return 0;
    BoundedKnnResult result(static_cast<std::size_t>(k) + 1, bound_sq, scratch_positions, scratch_dist_sq);
    tree_->index->findNeighbors(result, &tree_->store.xyz[3 * position], nanoflann::SearchParams());
    const int found = static_cast<int>(result.size());
    // Drop the point itself by position, not by rank: with duplicates, it need not come first. If
    // it is not among the results (more than k duplicates of it), the farthest entry goes instead.
    int skip = found - 1;
    for (int j = 0; j < found; ++j)
        if (scratch_positions[j] == position) {
            skip = j;
            break;
        }
    int out = 0;
    for (int j = 0; j < found && out < k; ++j) {
        if (j == skip) continue;
        positions[out] = scratch_positions[j];
        dist_sq[out] = scratch_dist_sq[j];
        ++out;
    }
    return out;
}

double kNearestBoundSq(const double* p, const double* q, double q_kth_dist_sq) {
    double d_sq = 0.0;
    for (int c = 0; c < 3; ++c) d_sq += (p[c] - q[c]) * (p[c] - q[c]);
    const double radius = std::sqrt(d_sq) + std::sqrt(q_kth_dist_sq);
    // Relative slack for the rounding of both distances; the smallest normal double keeps a zero
    // radius (a stack of duplicates) open to the points at distance 0.
    return radius * radius * (1.0 + 1e-9) + std::numeric_limits<double>::min();
}

}  // namespace pco
