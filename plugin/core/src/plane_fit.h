// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// The per-point plane fit of stage 2 (Eq 5–7), shared by the standalone and the two-stage passes.
#pragma once

#include <cstdint>

#include <Eigen/Eigenvalues>

#include "pco/types.h"

namespace pco {
namespace detail {

// Below this ratio of the middle to the largest eigenvalue the neighbourhood is a line or a
// point, and the plane through it is undefined.
constexpr double kMinPlanarity = 1e-12;

inline void requireSurfaceVariation(const char* function, double max_surface_variation) {
    if (!(max_surface_variation > 0.0 && max_surface_variation <= 1.0))
        throw std::invalid_argument(std::string(function) + ": max_surface_variation must be in (0, 1], got " +
                                    std::to_string(max_surface_variation));
}

/// Writes to \p out point \p i of \p points projected onto the PCA plane of its \p count neighbours;
/// returns false, leaving \p out alone, when that plane is undefined or the neighbourhood is not flat.
inline bool projectOntoNeighbourPlane(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                                      double max_surface_variation,
                                      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver, double* out) {
    const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
    // Centre on p before summing so that georeferenced offsets do not eat the precision.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j = 0; j < count; ++j) mean += Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p;
    mean /= count;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (int j = 0; j < count; ++j) {
        const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p - mean;
        covariance.noalias() += d * d.transpose();
    }
    covariance /= count;
    solver.computeDirect(covariance);
    const Eigen::Vector3d eigenvalues = solver.eigenvalues();  // ascending
    if (!(eigenvalues(1) > kMinPlanarity * eigenvalues(2))) return false;
    if (eigenvalues(0) > max_surface_variation * eigenvalues.sum()) return false;
    const Eigen::Vector3d normal = solver.eigenvectors().col(0);
    const double deviation = (-mean).dot(normal);  // (p − p̄)·n, Eq 6
    Eigen::Map<Eigen::Vector3d> moved(out);
    moved = p - deviation * normal;  // Eq 7
    return true;
}

}  // namespace detail
}  // namespace pco
