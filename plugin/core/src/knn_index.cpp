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

/// nanoflann result set that keeps every point of a closed ball, up to a capacity, and stops the
/// search once the capacity is exceeded.
class BallCollector {
public:
    BallCollector(double radius_sq, int capacity, std::uint32_t* indices, double* dist_sq)
        : radius_sq_(radius_sq),
          // nanoflann admits candidates strictly inside worstDist(): widen by one ulp to close the ball.
          search_radius_sq_(std::nextafter(radius_sq, std::numeric_limits<double>::infinity())),
          capacity_(capacity), indices_(indices), dist_sq_(dist_sq) {}

    std::size_t size() const { return static_cast<std::size_t>(count_); }
    bool full() const { return true; }
    double worstDist() const { return search_radius_sq_; }
    bool addPoint(double dist_sq, std::uint32_t index) {
        if (dist_sq > radius_sq_) return true;
        if (count_ == capacity_) {
            overflow_ = true;
            return false;
        }
        indices_[count_] = index;
        dist_sq_[count_] = dist_sq;
        ++count_;
        return true;
    }
    bool overflow() const { return overflow_; }

private:
    double radius_sq_, search_radius_sq_;
    int capacity_;
    std::uint32_t* indices_;
    double* dist_sq_;
    int count_ = 0;
    bool overflow_ = false;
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

int KnnIndex::neighborsWithin(std::size_t i, int k, double radius_sq, std::uint32_t* indices,
                              double* dist_sq) const {
    const std::uint32_t self = tree_->slot[i];
    // Room for k neighbours and i itself; one more point means a tie at the ball's surface.
    BallCollector ball(radius_sq, k + 1, indices, dist_sq);
    tree_->index->radiusSearchCustomCallback(&tree_->store.xyz[3 * static_cast<std::size_t>(self)], ball);
    if (ball.overflow() || ball.size() != static_cast<std::size_t>(k) + 1) return -1;
    int out = 0;
    for (int j = 0; j <= k; ++j) {
        if (indices[j] == self) continue;
        indices[out] = tree_->order[indices[j]];
        dist_sq[out] = dist_sq[j];
        ++out;
    }
    return out == k ? k : -1;
}

int KnnIndex::neighborsOf(std::size_t i, int k, std::uint32_t* indices, double* dist_sq,
                          std::uint32_t* scratch_indices, double* scratch_dist_sq) const {
    const int found = query(&tree_->store.xyz[3 * static_cast<std::size_t>(tree_->slot[i])], k + 1,
                            scratch_indices, scratch_dist_sq);
    // Drop i itself by index, not by position: with duplicates, i need not come first. If i is not
    // among the results (more than k duplicates of it), the farthest entry goes instead.
    int skip = found - 1;
    for (int j = 0; j < found; ++j)
        if (scratch_indices[j] == i) {
            skip = j;
            break;
        }
    int out = 0;
    for (int j = 0; j < found && out < k; ++j) {
        if (j == skip) continue;
        indices[out] = scratch_indices[j];
        dist_sq[out] = scratch_dist_sq[j];
        ++out;
    }
    return out;
}

}  // namespace pco
