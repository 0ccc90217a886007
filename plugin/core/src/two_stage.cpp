// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/two_stage.h"

#include <algorithm>
#include <limits>
#include <string>

#include "detail.h"
#include "plane_fit.h"
#include "stage1.h"

namespace pco {

namespace {

// Stage 1 keeps this many neighbours beyond those stage 2 reads, so that a few removed neighbours
// rarely force a new search.
constexpr int kPlaneSpare = 6;

}  // namespace

std::size_t estimatedWorkingBytes(std::size_t n, const DensityParams& density, const PlaneParams& plane,
                                  bool project) {
    const int stored =
        std::min(density.k_neighbors, project ? detail::planeNeighbours(plane, n) + kPlaneSpare : kGraphNeighbors);
    // Index: coordinates, Morton order both ways, nanoflann's permutation and nodes (~64 B per
    // leaf of up to 20 points). Stage 1: d̄, spacing, pro, flags, union-find and grouping, neighbour
    // rows, and one block of neighbour lists. Output: the kept coordinates. Measured 258–270 B per
    // point at k = 50 with three plane scales, 100 k to 5 M points (benchmarks/RESULTS.md).
    const std::size_t per_point = 24 + 8 + 4 + 8 + 2 * 8 + 8 + 3 + 3 * 4 + 4 * static_cast<std::size_t>(std::max(stored, 1)) + 24;
    const int k = std::max(density.k_neighbors, 1);
    const std::size_t block = detail::blockPoints(n, k) * 4 * static_cast<std::size_t>(k);
    const std::size_t veil = density.use_viewpoint || density.estimate_viewpoint ? 3 * 8 + 1 : 0;  // spacing and gap, a copy, flags
    const std::size_t guard = project ? 4 + 16 + 8 : 0;  // each kept row's input index, plane fit, a variation copy
    return n * (per_point + veil + guard) + block + (1u << 20);
}

TwoStageResult removeOutliersTwoStage(PointsView points, const DensityParams& density, double threshold,
                                      const PlaneParams& plane, bool project, const ProgressFn& progress) {
    const std::size_t n = points.size;
    TwoStageResult result;
    if (n == 0) return result;
    const char* const name = "removeOutliersTwoStage";
    requireDensityParams(name, density, n);
    requireThreshold(name, threshold);
    const bool window = points.margin != nullptr;
    if (window) requireLocalModel(name, density);
    if (project) {
        detail::requireK(name, plane.k_neighbors, 3, n, "plane_k_neighbors");
        detail::requirePlaneGuards(name, plane);
    }

    detail::report(progress, 0);
    const KnnIndex index(points);
    detail::report(progress, detail::kIndexPercent);
    const PointsView ordered = index.orderedPoints();
    const std::vector<std::uint32_t>& order = index.spatialOrder();
    const int stored = project ? detail::planeNeighbours(plane, n) + kPlaneSpare : kGraphNeighbors;
    detail::Stage1Output stage1 = detail::runStage1(density, index, stored, threshold, progress, detail::kIndexPercent,
                                                    project ? 70 : 100, points.margin, points.role);
    result.threshold = stage1.threshold;
    const std::vector<OutlierReason> reasons = outlierReasons(stage1.density, result.threshold);  // by position
    const std::vector<std::uint8_t> removed = removedMask(reasons);
    // In a window: which points' stage 1 is exact, and which stage 2 fits (by position).
    const std::vector<std::uint8_t> exact_stage1 = window ? exactReasons(stage1.density, reasons) : std::vector<std::uint8_t>();
    std::vector<std::uint8_t> plane_exact(window ? n : 0, 0);
    std::vector<std::uint8_t> fitted(window ? n : 0, 1);
    for (std::size_t s = 0; s < fitted.size(); ++s) fitted[s] = !points.role || points.role[order[s]] == kOwnPoint;
    result.reasons = detail::toCallerOrder(reasons, index);
    result.outliers = detail::toCallerOrder(removed, index);

    std::vector<std::uint32_t> kept_row(n);  // input index -> row in kept_xyz
    const std::size_t kept = n - static_cast<std::size_t>(std::count(removed.begin(), removed.end(), 1));
    std::vector<std::uint32_t> kept_input(project ? kept : 0);  // row in kept_xyz -> input index
    result.kept_xyz.resize(3 * kept);
    for (std::size_t i = 0, row = 0; i < n; ++i) {
        if (result.outliers[i]) continue;
        kept_row[i] = static_cast<std::uint32_t>(row);
        if (project) kept_input[row] = static_cast<std::uint32_t>(i);
        std::copy(points.point(i), points.point(i) + 3, &result.kept_xyz[3 * row++]);
    }
    if (project) {
        if (static_cast<std::size_t>(plane.k_neighbors) + 1 > kept)
            throw std::invalid_argument(std::string(name) + ": only " + std::to_string(kept) +
                                        " points remain after stage 1, fewer than plane_k_neighbors + 1 = " +
                                        std::to_string(plane.k_neighbors + 1));
        // The neighbours the widest plane reads, of the kept points other than the point itself.
        const int k = detail::planeNeighbours(plane, kept);
        const long long count = static_cast<long long>(n);
        detail::Progress pass(progress, n, 70, 100);
        std::vector<detail::PlaneFit> fits(kept);  // by row of kept_xyz
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads))
        {
            std::vector<std::uint32_t> chosen(k), wide, scratch;
            std::vector<double> wide_dist_sq, scratch_dist_sq;
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
#pragma omp for schedule(dynamic, 256)
            for (long long s = 0; s < count; ++s) {
                if (!pass.advance() || removed[s]) continue;
                // The k nearest kept points: the kept ones among stage 1's sorted neighbours, or, when
                // too many of those were removed, among ever wider searches of the full cloud.
                if (window && !fitted[s]) continue;
                const std::uint32_t* row = &stage1.neighbors[s * stage1.stored];
                // In a window, a point's plane is the whole cloud's when every point nearer than its k-th
                // kept neighbour is one whose stage 1 is exact (so kept or not as in the whole cloud).
                bool known = true;
                int found = 0;
                for (int j = 0; j < stage1.stored && found < k; ++j) {
                    if (window) known = known && exact_stage1[row[j]];
                    if (!removed[row[j]]) chosen[found++] = row[j];
                }
                for (std::size_t wanted = 2 * stage1.stored; found < k; wanted *= 2) {
                    const int width = static_cast<int>(std::min(wanted, n - 1));
                    wide.resize(width);
                    wide_dist_sq.resize(width);
                    scratch.resize(width + 1);
                    scratch_dist_sq.resize(width + 1);
                    const int got = index.neighborsOfPosition(s, width, wide.data(), wide_dist_sq.data(),
                                                              scratch.data(), scratch_dist_sq.data());
                    found = 0;
                    known = true;
                    for (int j = 0; j < got && found < k; ++j) {
                        if (window) known = known && exact_stage1[wide[j]];
                        if (!removed[wide[j]]) chosen[found++] = wide[j];
                    }
                }
                const std::size_t out_row = kept_row[order[s]];
                fits[out_row] =
                    detail::fitAndProject(ordered, s, chosen.data(), k, plane, solver, &result.kept_xyz[3 * out_row]);
                if (window) {
                    const double reach = (Eigen::Map<const Eigen::Vector3d>(ordered.point(chosen[k - 1])) -
                                          Eigen::Map<const Eigen::Vector3d>(ordered.point(s))).norm();
                    plane_exact[s] = known && reach < points.margin[order[s]];
                }
            }
        }
        pass.throwIfCancelled();
        result.guard = window ? std::numeric_limits<double>::infinity() : detail::guardFor(plane, fits);
        if (window)
            for (const detail::PlaneFit& fit : fits) result.variation.push_back(fit.variation);
        result.projected =
            detail::applyGuard(result.guard, fits, points.data, result.kept_xyz.data(), kept_input.data());
    }
    if (window) {
        result.exact = detail::toCallerOrder(exact_stage1, index);
        result.plane_exact = detail::toCallerOrder(plane_exact, index);
    }
    result.density = detail::toCallerOrder(stage1.density, index);
    return result;
}

}  // namespace pco
