// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "density_models.h"

#include <algorithm>
#include <cmath>

#include "plane_fit.h"

namespace pco {
namespace detail {

double nearestSpacing(const double* dist, int k) {
    const int count = std::min(k, kSpacingNeighbors);
    double sum = 0.0;
    for (int j = 0; j < count; ++j) sum += dist[j];
    return sum / count;
}

double probabilityFromDistances(const double* dist, int count, double scale) {
    double density = 0.0;
    for (int j = 0; j < count; ++j) {
        if (scale > 0.0)
            density += std::exp(-dist[j] / scale);
        else if (dist[j] == 0.0)
            density += 1.0;
    }
    return 1.0 - density / count;
}

bool onDenseSurface(PointsView points, std::size_t s, const std::uint32_t* dense, int count, double scale) {
    if (count < 3) return false;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    const LocalPlane plane = fitLocalPlane(points, s, dense, count, solver);
    const double sum = plane.eigenvalues.sum();
    if (!(sum > 0.0) || plane.eigenvalues(0) > kDenseSurfaceFlatness * sum) return false;
    if (!(plane.eigenvalues(1) > kMinPlanarity * plane.eigenvalues(2))) return false;  // a line or a point: no plane
    const double smallest = std::max(plane.eigenvalues(0), 0.0);
    const double tolerance = kDenseSurfaceSigmas * std::sqrt(smallest) + kDenseSurfaceSlack * scale;
    if (std::abs(plane.centroid_offset.dot(plane.normal)) <= tolerance) return true;
    // Off the plane: on the quadric, where the patch is a curved sheet (kDenseSurfaceMinWidth, kDenseSurfaceCurvedShare).
    if (count <= kQuadricTerms || plane.eigenvalues(1) < kDenseSurfaceMinWidth * plane.eigenvalues(2)) return false;
    const QuadricFit quadric = fitQuadric(points, s, dense, count, plane, std::numeric_limits<double>::infinity());
    const double plane_residual_variance = smallest * count / (count - 3);
    return quadric.defined && quadric.residual_variance <= kDenseSurfaceCurvedShare * plane_residual_variance &&
           std::abs(quadric.deviation) <= tolerance;
}

namespace {

double meanOf(const double* values, int count) {
    double sum = 0.0;
    for (int j = 0; j < count; ++j) sum += values[j];
    return sum / count;
}

/// d̄ = the point's own mean neighbour distance d̄_i (Eq 1): the paper read literally.
class PointModel : public DensityModel {
public:
    double statistic(const double* dist, int k) const override { return meanOf(dist, k); }
    double probability(const double* dist, int k, double own, double*) const override {
        return probabilityFromDistances(dist, k, own);
    }
};

/// d̄ = the mean of d̄_i over the whole cloud.
class GlobalModel : public DensityModel {
public:
    double statistic(const double* dist, int k) const override { return meanOf(dist, k); }
    bool reducesOverCloud() const override { return true; }
    void reduce(const std::vector<double>& statistics) override {
        // Serial, so that the scale does not depend on the thread count.
        double sum = 0.0;
        for (double d : statistics) sum += d;
        mean_over_cloud_ = sum / static_cast<double>(statistics.size());
    }
    double probability(const double* dist, int k, double, double*) const override {
        return probabilityFromDistances(dist, k, mean_over_cloud_);
    }

private:
    double mean_over_cloud_ = 0.0;
};

/// d̄ = the mean of the k neighbours' own d̄_j.
class NeighborhoodModel : public DensityModel {
public:
    double statistic(const double* dist, int k) const override { return meanOf(dist, k); }
    bool fromNeighbours() const override { return true; }
    double probability(const double* dist, int k, double, double* around) const override {
        return probabilityFromDistances(dist, k, meanOf(around, k));
    }
};

/// Eq 2 over the kSpacingNeighbors nearest, d̄ = the (k / kSurroundingsRankDivisor)-th smallest
/// spacing among the k neighbours: the densest part of the point's surroundings.
class SurroundingsModel : public DensityModel {
public:
    double statistic(const double* dist, int k) const override { return nearestSpacing(dist, k); }
    bool fromNeighbours() const override { return true; }
    int measuredFrom(int k) const override { return std::min(k, kSpacingNeighbors); }
    int counted(int k) const override { return std::min(k, kSpacingNeighbors); }
    double probability(const double* dist, int k, double, double* around) const override {
        return probabilityFromDistances(dist, counted(k), denseScale(around, k));
    }
    int denseNeighbours(int k) const override { return std::max(1, k / kSurroundingsRankDivisor); }
    double denseScale(double* around, int k) const override {
        const int rank = denseNeighbours(k);
        std::nth_element(around, around + rank - 1, around + k);
        return around[rank - 1];
    }
};

}  // namespace

std::unique_ptr<DensityModel> makeDensityModel(DensityScale scale) {
    switch (scale) {
    case DensityScale::Point: return std::unique_ptr<DensityModel>(new PointModel);
    case DensityScale::Global: return std::unique_ptr<DensityModel>(new GlobalModel);
    case DensityScale::Neighborhood: return std::unique_ptr<DensityModel>(new NeighborhoodModel);
    case DensityScale::Surroundings: break;
    }
    return std::unique_ptr<DensityModel>(new SurroundingsModel);
}

}  // namespace detail
}  // namespace pco
