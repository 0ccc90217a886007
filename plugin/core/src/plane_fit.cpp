// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "plane_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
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

namespace {

/// The plane of point \p i's \p neighbors on side \p wanted (the first \p count of them), and its residual σ²
/// (λ0 m / (m − 3)); \p members is scratch.
std::pair<LocalPlane, double> sidePlane(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                                        const std::vector<std::uint8_t>& side, std::uint8_t wanted,
                                        std::vector<std::uint32_t>& members,
                                        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver) {
    members.clear();
    for (int j = 0; j < count; ++j)
        if (side[j] == wanted) members.push_back(neighbors[j]);
    const int m = static_cast<int>(members.size());
    const LocalPlane plane = fitLocalPlane(points, i, members.data(), m, solver);
    return {plane, std::max(plane.eigenvalues(0), 0.0) * m / std::max(m - 3, 1)};
}

}  // namespace

FacesLook ontoThinPartFace(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count, int fitted,
                           double min_deviation_sigmas, FacesScratch& scratch, double* out) {
    std::vector<std::pair<double, std::uint32_t>>& heights = scratch.heights;
    std::vector<std::uint8_t>& side = scratch.side;
    const int fewest = static_cast<int>(std::ceil(std::max<double>(kSheetMinPoints, kSheetMinShare * count)));
    if (count < 2 * fewest) return FacesLook::NoFaces;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    const LocalPlane all = fitLocalPlane(points, i, neighbors, count, solver);
    if (std::isnan(surfaceVariation(all))) return FacesLook::NoFaces;
    const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
    heights.resize(count);
    for (int j = 0; j < count; ++j)
        heights[j] = {(Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p).dot(all.normal), j};
    std::sort(heights.begin(), heights.end());
    // The split of the sorted heights with the least squared deviation from the two sides' means, from running sums.
    double total = 0.0, total_squares = 0.0;
    for (int j = 0; j < count; ++j) {
        total += heights[j].first;
        total_squares += heights[j].first * heights[j].first;
    }
    int low = fewest;
    double least = std::numeric_limits<double>::infinity(), sum = 0.0, squares = 0.0;
    for (int j = 0; j < count - fewest; ++j) {
        sum += heights[j].first;
        squares += heights[j].first * heights[j].first;
        const int l = j + 1;
        if (l < fewest) continue;
        const double below = squares - sum * sum / l;
        const double above = (total_squares - squares) - (total - sum) * (total - sum) / (count - l);
        if (below + above < least) {
            least = below + above;
            low = l;
        }
    }
    side.assign(count, 0);
    for (int j = low; j < count; ++j) side[heights[j].second] = 1;
    std::pair<LocalPlane, double> faces[2];
    for (int refit = 0;; ++refit) {
        const int upper = static_cast<int>(std::count(side.begin(), side.end(), 1));
        if (upper < fewest || count - upper < fewest) return FacesLook::NoFaces;
        for (std::uint8_t f = 0; f < 2; ++f)
            faces[f] = sidePlane(points, i, neighbors, count, side, f, scratch.members, solver);
        if (std::isnan(surfaceVariation(faces[0].first)) || std::isnan(surfaceVariation(faces[1].first)))
            return FacesLook::NoFaces;
        if (refit == kFacesRefits) break;
        bool changed = false;
        for (int j = 0; j < count; ++j) {
            const Eigen::Vector3d q = Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p;
            const double off_lower = std::abs((q - faces[0].first.centroid_offset).dot(faces[0].first.normal));
            const double off_upper = std::abs((q - faces[1].first.centroid_offset).dot(faces[1].first.normal));
            const std::uint8_t nearer = off_upper < off_lower ? 1 : 0;
            changed = changed || nearer != side[j];
            side[j] = nearer;
        }
        if (!changed) break;
    }
    const LocalPlane& lower = faces[0].first;
    const LocalPlane& upper = faces[1].first;
    const double cosine = lower.normal.dot(upper.normal);
    if (!(std::abs(cosine) >= kSheetMinCosine)) return FacesLook::NoFaces;
    const Eigen::Vector3d across = (cosine < 0.0 ? -lower.normal : lower.normal) + upper.normal;
    const double apart = std::abs((upper.centroid_offset - lower.centroid_offset).dot(across.normalized()));
    const double sigma = std::sqrt(std::max(faces[0].second, faces[1].second));
    if (!(apart > kFacesApartSigmas * sigma)) return FacesLook::NoFaces;
    // The point's own fit crosses both faces, or it decides.
    const int fitted_upper = static_cast<int>(std::count(side.begin(), side.begin() + fitted, 1));
    if (fitted_upper == 0 || fitted_upper == fitted) return FacesLook::NoFaces;
    // (p − p̄)·n from each face; the nearer decides.
    const double off[2] = {-lower.centroid_offset.dot(lower.normal), -upper.centroid_offset.dot(upper.normal)};
    const int nearer = std::abs(off[1]) < std::abs(off[0]) ? 1 : 0;
    Eigen::Map<Eigen::Vector3d> moved(out);
    if (!(std::abs(off[nearer]) > min_deviation_sigmas * std::sqrt(faces[nearer].second))) {
        moved = p;
        return FacesLook::Stays;
    }
    moved = p - off[nearer] * faces[nearer].first.normal;
    return FacesLook::Moves;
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
