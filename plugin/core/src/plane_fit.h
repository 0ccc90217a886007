// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 2 (private): the per-point plane fit (Eq 5) and the rule that moves the point (Eq 6–7),
// shared by the standalone and the two-stage passes.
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

/// The PCA plane of a point's neighbours (Eq 5), relative to the point.
struct LocalPlane {
    Eigen::Vector3d centroid_offset;  ///< p̄ − p
    Eigen::Vector3d normal;           ///< the eigenvector of the smallest eigenvalue
    Eigen::Vector3d eigenvalues;      ///< of the covariance, ascending
};

/// The plane of the \p count neighbours of point \p i of \p points.
inline LocalPlane fitLocalPlane(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                                Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver) {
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
    return {mean, solver.eigenvectors().col(0), solver.eigenvalues()};
}

/// Stage 2's displacement rule: the point moves onto its local plane (Eq 6–7) where that plane is
/// defined and the neighbourhood flat, its surface variation λ0 / (λ0 + λ1 + λ2) at most the guard's
/// bound (1: always, as in the paper). A new rule is a new struct with the same displace().
struct EdgeGuardedProjection {
    double max_surface_variation;

    /// Writes the moved point \p p to \p out and returns true, or returns false leaving \p out alone.
    bool displace(const double* p, const LocalPlane& plane, double* out) const {
        const Eigen::Vector3d& eigenvalues = plane.eigenvalues;
        if (!(eigenvalues(1) > kMinPlanarity * eigenvalues(2))) return false;
        if (eigenvalues(0) > max_surface_variation * eigenvalues.sum()) return false;
        const double deviation = (-plane.centroid_offset).dot(plane.normal);  // (p − p̄)·n, Eq 6
        Eigen::Map<Eigen::Vector3d> moved(out);
        moved = Eigen::Map<const Eigen::Vector3d>(p) - deviation * plane.normal;  // Eq 7
        return true;
    }
};

/// Point \p i of \p points moved by \p rule from the plane of its \p count neighbours, into \p out;
/// false, leaving \p out alone, when the rule keeps it.
template <class Rule>
bool projectOntoNeighbourPlane(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                               const Rule& rule, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver, double* out) {
    return rule.displace(points.point(i), fitLocalPlane(points, i, neighbors, count, solver), out);
}

}  // namespace detail
}  // namespace pco
