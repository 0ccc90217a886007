// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "plane_fit.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pco {
namespace detail {

void requirePlaneGuards(const char* function, const PlaneParams& params) {
    if (!(params.max_surface_variation > 0.0 && params.max_surface_variation <= 1.0))
        throw std::invalid_argument(std::string(function) + ": max_surface_variation must be in (0, 1], got " +
                                    std::to_string(params.max_surface_variation));
    if (!(params.noise_guard_factor >= 0.0 && std::isfinite(params.noise_guard_factor)))
        throw std::invalid_argument(std::string(function) + ": noise_guard_factor must be finite and >= 0, got " +
                                    std::to_string(params.noise_guard_factor));
    if (!(params.min_deviation_sigmas >= 0.0 && std::isfinite(params.min_deviation_sigmas)))
        throw std::invalid_argument(std::string(function) + ": min_deviation_sigmas must be finite and >= 0, got " +
                                    std::to_string(params.min_deviation_sigmas));
    if (params.plane_scales < 1)
        throw std::invalid_argument(std::string(function) + ": plane_scales must be >= 1, got " +
                                    std::to_string(params.plane_scales));
}

double guardFor(const PlaneParams& params, const std::vector<PlaneFit>& fits) {
    // In single precision, as MeshLab's float parameters are: a tiled run hands the whole cloud's guard to
    // each window's filter exactly.
    const auto single = [](double guard) { return static_cast<double>(static_cast<float>(guard)); };
    if (params.noise_guard_factor == 0.0) return single(params.max_surface_variation);
    std::vector<double> defined;
    defined.reserve(fits.size());
    for (const PlaneFit& fit : fits)
        if (!std::isnan(fit.variation)) defined.push_back(fit.variation);
    if (defined.empty()) return single(params.max_surface_variation);
    const std::size_t mid = defined.size() / 2;
    std::nth_element(defined.begin(), defined.begin() + mid, defined.end());
    return single(std::max(params.max_surface_variation, params.noise_guard_factor * defined[mid]));
}

namespace {

/// The plane of the \p count neighbours of point \p i that \p sheet lists (height, neighbour).
LocalPlane sheetPlane(PointsView points, std::size_t i, const std::pair<double, std::uint32_t>* sheet, int count,
                      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver) {
    const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j = 0; j < count; ++j) mean += Eigen::Map<const Eigen::Vector3d>(points.point(sheet[j].second)) - p;
    PlaneSums sums(points, i, mean / count);
    for (int j = 0; j < count; ++j) sums.add(sheet[j].second);
    return sums.plane(solver);
}

/// Mean and standard deviation of \p count heights.
std::pair<double, double> spreadOf(const std::pair<double, std::uint32_t>* sheet, int count) {
    double sum = 0.0;
    for (int j = 0; j < count; ++j) sum += sheet[j].first;
    const double mean = sum / count;
    double squares = 0.0;
    for (int j = 0; j < count; ++j) squares += (sheet[j].first - mean) * (sheet[j].first - mean);
    return {mean, std::sqrt(squares / count)};
}

}  // namespace

bool ontoNearerSheet(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                     const Eigen::Vector3d& across, double min_deviation_sigmas,
                     std::vector<std::pair<double, std::uint32_t>>& heights, double* out) {
    const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
    heights.resize(count);
    for (int j = 0; j < count; ++j)
        heights[j] = {(Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p).dot(across), neighbors[j]};
    std::sort(heights.begin(), heights.end());
    int low = 0;  // the lower sheet's size: the widest gap (the first of equal ones) lies after it
    double widest = -1.0;
    for (int j = 0; j + 1 < count; ++j) {
        const double gap = heights[j + 1].first - heights[j].first;
        if (gap > widest) {
            widest = gap;
            low = j + 1;
        }
    }
    const int high = count - low;
    const double fewest = std::max<double>(kSheetMinPoints, kSheetMinShare * count);
    if (low < fewest || high < fewest) return false;
    const std::pair<double, double> lower = spreadOf(heights.data(), low), upper = spreadOf(heights.data() + low, high);
    if (!(widest > kSheetGapSpreads * std::max(lower.second, upper.second))) return false;
    // The point (height 0) lies in neither sheet.
    if ((heights[0].first <= 0.0 && 0.0 <= heights[low - 1].first) ||
        (heights[low].first <= 0.0 && 0.0 <= heights[count - 1].first))
        return false;
    const bool low_nearer = std::abs(lower.first) < std::abs(upper.first);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    const LocalPlane nearer = low_nearer ? sheetPlane(points, i, heights.data(), low, solver)
                                         : sheetPlane(points, i, heights.data() + low, high, solver);
    const LocalPlane farther = low_nearer ? sheetPlane(points, i, heights.data() + low, high, solver)
                                          : sheetPlane(points, i, heights.data(), low, solver);
    if (std::isnan(surfaceVariation(nearer)) || std::isnan(surfaceVariation(farther)) ||
        !(std::abs(nearer.normal.dot(farther.normal)) >= kSheetMinCosine))
        return false;
    const double deviation = -nearer.centroid_offset.dot(nearer.normal);  // (p − p̄)·n, Eq 6
    if (!(std::abs(deviation) > min_deviation_sigmas * std::sqrt(std::max(nearer.eigenvalues(0), 0.0)))) return false;
    const Eigen::Vector3d footprint = -nearer.centroid_offset - deviation * nearer.normal;
    if (!(footprint.squaredNorm() <= kSheetFootprintSpreads * kSheetFootprintSpreads *
                                         (nearer.eigenvalues(1) + nearer.eigenvalues(2))))
        return false;
    Eigen::Map<Eigen::Vector3d> moved(out);
    moved = p - deviation * nearer.normal;
    return true;
}

std::size_t applyGuard(double guard, const std::vector<PlaneFit>& fits, const double* original, double* moved,
                       const std::uint32_t* source, const std::uint32_t* target) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < fits.size(); ++i) {
        if (target[i] == kNoRow) continue;
        if (fits[i].variation <= guard) {  // false for NaN
            kept += fits[i].off_plane;
            continue;
        }
        const double* from = original + 3 * static_cast<std::size_t>(source[i]);
        std::copy(from, from + 3, moved + 3 * static_cast<std::size_t>(target[i]));
    }
    return kept;
}

}  // namespace detail
}  // namespace pco
