// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/plane_projection.h"

#include <cmath>

#include "detail.h"
#include "pco/knn_index.h"
#include "plane_fit.h"

namespace pco {

Projection projectToLocalPlanes(PointsView points, const PlaneParams& params, const ProgressFn& progress) {
    const std::size_t n = points.size;
    Projection result;
    if (n == 0) return result;
    detail::requireK("projectToLocalPlanes", params.k_neighbors, 3, n);
    detail::requirePlaneGuards("projectToLocalPlanes", params);
    const int k = detail::planeNeighbours(params, n);
    const long long count = static_cast<long long>(n);

    detail::report(progress, 0);
    const KnnIndex index(points);
    detail::report(progress, detail::kIndexPercent);
    const PointsView ordered = index.orderedPoints();  // queries in spatial order: cache-friendly
    const std::vector<std::uint32_t>& order = index.spatialOrder();
    std::vector<double>& projected = result.xyz;
    projected.assign(points.data, points.data + 3 * n);
    std::vector<detail::PlaneFit> fits(n);  // by input index, as projected
    if (points.margin) result.exact.resize(n);
    detail::Progress pass(progress, n, detail::kIndexPercent, 100);
#pragma omp parallel num_threads(detail::threadCount(params.num_threads))
    {
        std::vector<std::uint32_t> positions(k), scratch_positions(k + 1);
        std::vector<double> dist_sq(k), scratch_dist_sq(k + 1);
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
#pragma omp for schedule(dynamic, 256)
        for (long long s = 0; s < count; ++s) {
            if (!pass.advance() || (points.margin && points.role && points.role[order[s]] != kOwnPoint)) continue;
            const int found = index.neighborsOfPosition(s, k, positions.data(), dist_sq.data(),
                                                        scratch_positions.data(), scratch_dist_sq.data());
            const std::size_t row = order[s];
            fits[row] = detail::fitAndProject(ordered, s, positions.data(), found, params, solver, &projected[3 * row]);
            if (points.margin) result.exact[row] = std::sqrt(dist_sq[found - 1]) < points.margin[row];
        }
    }
    pass.throwIfCancelled();
    result.guard = detail::guardFor(params, fits);
    result.moved = detail::applyGuard(result.guard, fits, points.data, projected.data());
    if (points.margin)
        for (const detail::PlaneFit& fit : fits) result.variation.push_back(fit.variation);
    return result;
}

std::size_t estimatedProjectionBytes(std::size_t n) {
    // Index: coordinates, Morton order both ways, nanoflann's permutation and nodes. Output: n × 3,
    // and each point's surface variation for the guard (and its copy for the median).
    const std::size_t per_point = 24 + 3 * 4 + 8 + 24 + 2 * 16;
    return n * per_point + (1u << 20);
}

}  // namespace pco
