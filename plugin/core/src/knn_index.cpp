// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/knn_index.h"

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
// Queries dominate (n of them, each k ≈ 50): nanoflann's README suggests larger leaves then.
constexpr std::size_t kLeafMaxSize = 20;

}  // namespace

struct KnnIndex::Tree {
    PointStore store;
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
    tree_->store.xyz.assign(points.data, points.data + 3 * points.size);
    tree_->index.reset(new Tree3(3, tree_->store, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafMaxSize)));
}

KnnIndex::~KnnIndex() = default;

std::size_t KnnIndex::size() const { return tree_->store.kdtree_get_point_count(); }

int KnnIndex::query(const double* xyz, int k, std::uint32_t* indices, double* dist_sq) const {
    if (k <= 0 || size() == 0) return 0;
    return static_cast<int>(tree_->index->knnSearch(xyz, static_cast<std::size_t>(k), indices, dist_sq));
}

int KnnIndex::neighborsOf(std::size_t i, int k, std::uint32_t* indices, double* dist_sq,
                          std::uint32_t* scratch_indices, double* scratch_dist_sq) const {
    const int found = query(&tree_->store.xyz[3 * i], k + 1, scratch_indices, scratch_dist_sq);
    // Drop i itself by index, not by position: with duplicates, i need not come first. If i is not
    // among the results (more than k duplicates of it), the farthest entry goes instead.
    int skip = found - 1;
    for (int j = 0; j < found; ++j)
        if (scratch_indices[j] == i) { skip = j; break; }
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
