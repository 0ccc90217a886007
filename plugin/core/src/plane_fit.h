// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 2 (private): the per-point plane fit (Eq 5), the move onto it (Eq 6–7) and the rule that
// decides which points move, shared by the standalone and the two-stage passes.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "pco/types.h"

namespace pco {
namespace detail {

// Below this ratio of the middle to the largest eigenvalue the neighbourhood is a line or a
// point, and the plane through it is undefined.
constexpr double kMinPlanarity = 1e-12;

/// Throws std::invalid_argument unless max_surface_variation is in (0, 1] and noise_guard_factor
/// finite and ≥ 0.
void requirePlaneGuards(const char* function, const PlaneParams& params);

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

/// λ0 / (λ0 + λ1 + λ2), or NaN where the plane is undefined (a line or a single point): such a
/// point stays put whatever the guard.
inline double surfaceVariation(const LocalPlane& plane) {
    const Eigen::Vector3d& eigenvalues = plane.eigenvalues;
    if (!(eigenvalues(1) > kMinPlanarity * eigenvalues(2))) return std::numeric_limits<double>::quiet_NaN();
    return eigenvalues(0) / eigenvalues.sum();
}

/// Eq 6–7: point \p p moved onto \p plane, into \p out.
inline void projectOntoPlane(const double* p, const LocalPlane& plane, double* out) {
    const double deviation = (-plane.centroid_offset).dot(plane.normal);  // (p − p̄)·n, Eq 6
    Eigen::Map<Eigen::Vector3d> moved(out);
    moved = Eigen::Map<const Eigen::Vector3d>(p) - deviation * plane.normal;  // Eq 7
}

/// Fits point \p i's plane, writes its projection to \p out and returns its surface variation
/// (NaN, \p out untouched, where the plane is undefined): the per-point half of stage 2.
inline double fitAndProject(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver, double* out) {
    const LocalPlane plane = fitLocalPlane(points, i, neighbors, count, solver);
    const double variation = surfaceVariation(plane);
    if (!std::isnan(variation)) projectOntoPlane(points.point(i), plane, out);
    return variation;
}

/// Stage 2's rule, decided once every point's plane is known: a point keeps its move when its surface
/// variation is at most the guard, max(max_surface_variation, noise_guard_factor × the cloud's
/// median), so that the guard follows the scanner's noise as the automatic δ of stage 1 follows the
/// cloud. A new rule replaces guardFor() and the test in applyGuard().
double guardFor(const PlaneParams& params, const std::vector<double>& variations);

/// Puts back every point of \p moved (n × 3, same rows as \p variations) whose variation exceeds
/// \p guard or is NaN, from row \p source[i] (i without \p source) of \p original; returns how many
/// points keep their move.
std::size_t applyGuard(double guard, const std::vector<double>& variations, const double* original, double* moved,
                       const std::uint32_t* source = nullptr);

}  // namespace detail
}  // namespace pco
