// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "neighbour_blocks.h"

#include <cmath>
#include <limits>
#include <vector>

namespace pco {
namespace detail {

namespace {

/// One thread's buffers, allocated once per traversal rather than per point.
struct ThreadBuffers {
    explicit ThreadBuffers(int k)
        : dist_sq(k), dist(k), scratch_positions(k + 1), scratch_dist_sq(k + 1), scratch(2 * k + 2) {}

    std::vector<double> dist_sq;
    std::vector<double> dist;
    std::vector<std::uint32_t> scratch_positions;  // nanoflann's, one more than k
    std::vector<double> scratch_dist_sq;
    std::vector<double> scratch;                   // the visitor's
    std::vector<std::uint32_t> early_positions;
    std::vector<std::uint32_t> ahead;  // neighbours in later blocks, not measured yet
    long long last = -1;               // the position this thread searched last
    double last_kth_dist_sq = 0.0;     // and its squared distance to its k-th neighbour

    void takeRoots(int k) {
        for (int j = 0; j < k; ++j) dist[j] = std::sqrt(dist_sq[j]);
    }
};

}  // namespace

void visitNeighbourBlocks(const KnnIndex& index, int k, std::size_t block_points, int threads, Progress& pass,
                          NeighbourVisitor& visitor) {
    const PointsView points = index.orderedPoints();
    const std::size_t n = points.size;
    const bool from_neighbours = visitor.finishesFromNeighbours();
    std::vector<std::uint32_t> block_positions(block_points * k);
    std::vector<std::uint32_t> ahead;
#pragma omp parallel num_threads(threads)
    {
        ThreadBuffers buffers(k);
        for (std::size_t begin = 0; begin < n; begin += block_points) {
            const long long end = static_cast<long long>(std::min(n, begin + block_points));
            buffers.ahead.clear();
#pragma omp for schedule(dynamic, 256)
            for (long long s = static_cast<long long>(begin); s < end; ++s) {
                if (!pass.advance() || !visitor.wanted(s)) continue;
                std::uint32_t* positions = &block_positions[(s - begin) * k];
                // Successive positions of a thread are mostly neighbours: the last one bounds the search.
                const double bound_sq = buffers.last >= 0 ? kNearestBoundSq(points.point(s), points.point(buffers.last),
                                                                             buffers.last_kth_dist_sq)
                                                          : std::numeric_limits<double>::infinity();
                index.neighborsOfPosition(s, k, positions, buffers.dist_sq.data(), buffers.scratch_positions.data(),
                                          buffers.scratch_dist_sq.data(), bound_sq);
                buffers.last = s;
                buffers.last_kth_dist_sq = buffers.dist_sq[k - 1];
                buffers.takeRoots(k);
                visitor.visit(s, positions, buffers.dist.data());
                if (from_neighbours)
                    for (int j = 0; j < k; ++j)
                        if ((positions[j] >= end || !visitor.wanted(positions[j])) && !visitor.measured(positions[j]))
                            buffers.ahead.push_back(positions[j]);
            }
            if (!from_neighbours) continue;
            // The neighbours in blocks still to come (a few percent of the points, along the block's
            // border) and those not wanted, each measured once; their own block searches the first again.
#pragma omp critical
            ahead.insert(ahead.end(), buffers.ahead.begin(), buffers.ahead.end());
#pragma omp barrier
#pragma omp single
            {
                std::sort(ahead.begin(), ahead.end());
                ahead.erase(std::unique(ahead.begin(), ahead.end()), ahead.end());
            }
            buffers.early_positions.resize(k);
#pragma omp for schedule(dynamic, 64)
            for (long long a = 0; a < static_cast<long long>(ahead.size()); ++a) {
                const std::uint32_t position = ahead[a];
                index.neighborsOfPosition(position, k, buffers.early_positions.data(), buffers.dist_sq.data(),
                                          buffers.scratch_positions.data(), buffers.scratch_dist_sq.data());
                buffers.takeRoots(k);
                visitor.measure(position, buffers.early_positions.data(), buffers.dist.data());
            }
#pragma omp for schedule(dynamic, 256)
            for (long long s = static_cast<long long>(begin); s < end; ++s)
                if (visitor.wanted(s)) visitor.finish(s, &block_positions[(s - begin) * k], buffers.scratch.data());
#pragma omp single
            ahead.clear();
        }
    }
}

}  // namespace detail
}  // namespace pco
