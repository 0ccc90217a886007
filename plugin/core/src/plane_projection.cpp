// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/plane_projection.h"

#include <string>

#include <Eigen/Eigenvalues>

#include "detail.h"
#include "pco/knn_index.h"

namespace pco {

namespace {

// Below this ratio of the middle to the largest eigenvalue the neighbourhood is a line or a
// point, and the plane through it is undefined.
constexpr double kMinPlanarity = 1e-12;

}  // namespace

std::vector<double> projectToLocalPlanes(PointsView points, const PlaneParams& params,
                                         const ProgressFn& progress) {
    const std::size_t n = points.size;
    if (n == 0) return {};
    detail::requireK("projectToLocalPlanes", params.k_neighbors, 3, n);
    if (!(params.max_surface_variation > 0.0 && params.max_surface_variation <= 1.0))
        throw std::invalid_argument("projectToLocalPlanes: max_surface_variation must be in (0, 1], got " +
                                    std::to_string(params.max_surface_variation));
    const int k = params.k_neighbors;
    const long long count = static_cast<long long>(n);

    KnnIndex index(points);
    std::vector<double> projected(points.data, points.data + 3 * n);
    detail::Progress pass(progress, n, 0, 100);
#pragma omp parallel num_threads(detail::threadCount(params.num_threads))
    {
        std::vector<std::uint32_t> indices(k), scratch_indices(k + 1);
        std::vector<double> dist_sq(k), scratch_dist_sq(k + 1);
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
#pragma omp for schedule(dynamic, 256)
        for (long long i = 0; i < count; ++i) {
            if (!pass.advance()) continue;
            const int found = index.neighborsOf(i, k, indices.data(), dist_sq.data(),
                                                scratch_indices.data(), scratch_dist_sq.data());
            const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
            // Centre on p before summing so that georeferenced offsets do not eat the precision.
            Eigen::Vector3d mean = Eigen::Vector3d::Zero();
            for (int j = 0; j < found; ++j) mean += Eigen::Map<const Eigen::Vector3d>(points.point(indices[j])) - p;
            mean /= found;
            Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
            for (int j = 0; j < found; ++j) {
                const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(points.point(indices[j])) - p - mean;
                covariance.noalias() += d * d.transpose();
            }
            covariance /= found;
            solver.compute(covariance);
            const Eigen::Vector3d eigenvalues = solver.eigenvalues();  // ascending
            if (!(eigenvalues(1) > kMinPlanarity * eigenvalues(2))) continue;
            if (eigenvalues(0) > params.max_surface_variation * eigenvalues.sum()) continue;
            const Eigen::Vector3d normal = solver.eigenvectors().col(0);
            const double deviation = (-mean).dot(normal);  // (p − p̄)·n, Eq 6
            Eigen::Map<Eigen::Vector3d> moved(&projected[3 * i]);
            moved = p - deviation * normal;  // Eq 7
        }
    }
    pass.throwIfCancelled();
    return projected;
}

}  // namespace pco
