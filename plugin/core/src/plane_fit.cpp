// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "plane_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "detail.h"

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
    if (!(params.plane_guard_factor >= 0.0 && std::isfinite(params.plane_guard_factor)))
        throw std::invalid_argument(std::string(function) + ": plane_guard_factor must be finite and >= 0, got " +
                                    std::to_string(params.plane_guard_factor));
    if (params.plane_scales < 1)
        throw std::invalid_argument(std::string(function) + ": plane_scales must be >= 1, got " +
                                    std::to_string(params.plane_scales));
}

Guard guardFor(const PlaneParams& params, const std::vector<PlaneFit>& fits) {
    // In single precision, as MeshLab's float parameters are: a tiled run hands the whole cloud's guard to
    // each window's filter exactly.
    const auto single = [](double guard) { return static_cast<double>(static_cast<float>(guard)); };
    // The upper median of the defined values of \p field, or NaN where none is.
    const auto median = [&](double PlaneFit::*field) {
        std::vector<double> defined;
        defined.reserve(fits.size());
        for (const PlaneFit& fit : fits)
            if (!std::isnan(fit.*field)) defined.push_back(fit.*field);
        if (defined.empty()) return std::numeric_limits<double>::quiet_NaN();
        const std::size_t mid = defined.size() / 2;
        std::nth_element(defined.begin(), defined.begin() + mid, defined.end());
        return defined[mid];
    };
    Guard guard;
    guard.surface = single(params.max_surface_variation);
    if (params.noise_guard_factor > 0.0) {
        const double surfaces = median(&PlaneFit::variation);
        if (!std::isnan(surfaces)) guard.surface = single(std::max(params.max_surface_variation,
                                                                   params.noise_guard_factor * surfaces));
    }
    if (params.plane_guard_factor > 0.0) {
        const double planes = median(&PlaneFit::plane_variation);
        if (!std::isnan(planes))
            guard.plane = single(std::max(params.max_surface_variation, params.plane_guard_factor * planes));
    }
    return guard;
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

constexpr std::uint8_t kNeitherFace = 2;

/// The plane of point \p i's \p neighbors on side \p wanted (the first \p count of them); \p members is scratch.
LocalPlane sidePlane(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                     const std::vector<std::uint8_t>& side, std::uint8_t wanted, std::vector<std::uint32_t>& members,
                     Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver) {
    members.clear();
    for (int j = 0; j < count; ++j)
        if (side[j] == wanted) members.push_back(neighbors[j]);
    return fitLocalPlane(points, i, members.data(), static_cast<int>(members.size()), solver);
}

/// Two parallel planes through the centroids of point \p i's neighbours on sides 0 and 1.
struct ParallelFaces {
    Eigen::Vector3d centroid_offset[2];  ///< each side's p̄ − p
    Eigen::Vector3d normal;              ///< the eigenvector of the smallest eigenvalue of both sides' pooled scatter
    double sigma_sq;                     ///< residual σ², λ0 m / (m − 4)
};

/// The faces of sides 0 and 1 of the first \p count \p neighbors, or false where their pooled scatter is a line or a
/// point.
bool fitParallelFaces(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                      const std::vector<std::uint8_t>& side, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver,
                      ParallelFaces& faces) {
    const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
    int members[2] = {0, 0};
    faces.centroid_offset[0].setZero();
    faces.centroid_offset[1].setZero();
    for (int j = 0; j < count; ++j) {
        if (side[j] == kNeitherFace) continue;
        faces.centroid_offset[side[j]] += Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p;
        ++members[side[j]];
    }
    for (int f = 0; f < 2; ++f) faces.centroid_offset[f] /= members[f];
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int j = 0; j < count; ++j) {
        if (side[j] == kNeitherFace) continue;
        const Eigen::Vector3d d =
            Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p - faces.centroid_offset[side[j]];
        scatter.noalias() += d * d.transpose();
    }
    const int m = members[0] + members[1];
    solver.computeDirect(scatter / m);
    const Eigen::Vector3d& eigenvalues = solver.eigenvalues();
    if (!(eigenvalues(1) > kMinPlanarity * eigenvalues(2))) return false;
    faces.normal = solver.eigenvectors().col(0);
    faces.sigma_sq = std::max(eigenvalues(0), 0.0) * m / std::max(m - 4, 1);
    return true;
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
    ParallelFaces faces;
    std::vector<double>& off = scratch.off;
    std::vector<double>& sorted_off = scratch.sorted_off;
    off.resize(count);
    for (int refit = 0;; ++refit) {
        const int upper = static_cast<int>(std::count(side.begin(), side.end(), 1));
        const int lower = static_cast<int>(std::count(side.begin(), side.end(), 0));
        if (upper < fewest || lower < fewest) return FacesLook::NoFaces;
        if (!fitParallelFaces(points, i, neighbors, count, side, solver, faces)) return FacesLook::NoFaces;
        if (refit == kFacesRefits) break;
        // Each neighbour to the nearer face, or to neither beyond kFacesTrimSpreads robust σ of them all.
        std::vector<std::uint8_t>& nearer = scratch.nearer;
        nearer.resize(count);
        for (int j = 0; j < count; ++j) {
            const Eigen::Vector3d q = Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p;
            const double off_lower = std::abs((q - faces.centroid_offset[0]).dot(faces.normal));
            const double off_upper = std::abs((q - faces.centroid_offset[1]).dot(faces.normal));
            nearer[j] = off_upper < off_lower ? 1 : 0;
            off[j] = std::min(off_lower, off_upper);
        }
        sorted_off.assign(off.begin(), off.end());
        const double limit = kFacesTrimSpreads * kMadToSigma * medianOf(sorted_off);
        bool changed = false;
        for (int j = 0; j < count; ++j) {
            const std::uint8_t now = off[j] > limit ? kNeitherFace : nearer[j];
            changed = changed || now != side[j];
            side[j] = now;
        }
        if (!changed) break;
    }
    // The faces are parallel each on its own too.
    const LocalPlane lower = sidePlane(points, i, neighbors, count, side, 0, scratch.members, solver);
    const LocalPlane upper = sidePlane(points, i, neighbors, count, side, 1, scratch.members, solver);
    if (std::isnan(surfaceVariation(lower)) || std::isnan(surfaceVariation(upper)) ||
        !(std::abs(lower.normal.dot(upper.normal)) >= kSheetMinCosine))
        return FacesLook::NoFaces;
    const double sigma = std::sqrt(faces.sigma_sq);
    const double apart = std::abs((faces.centroid_offset[1] - faces.centroid_offset[0]).dot(faces.normal));
    if (!(apart > kFacesApartSigmas * sigma)) return FacesLook::NoFaces;
    // The point's own fit crosses both faces, or it decides.
    const int fitted_upper = static_cast<int>(std::count(side.begin(), side.begin() + fitted, 1));
    const int fitted_lower = static_cast<int>(std::count(side.begin(), side.begin() + fitted, 0));
    if (fitted_upper == 0 || fitted_lower == 0) return FacesLook::NoFaces;
    // (p − p̄)·n from each face; the nearer decides.
    const double from[2] = {-faces.centroid_offset[0].dot(faces.normal), -faces.centroid_offset[1].dot(faces.normal)};
    const int nearer = std::abs(from[1]) < std::abs(from[0]) ? 1 : 0;
    Eigen::Map<Eigen::Vector3d> moved(out);
    if (!(std::abs(from[nearer]) > min_deviation_sigmas * sigma)) {
        moved = p;
        return FacesLook::Stays;
    }
    moved = p - from[nearer] * faces.normal;
    return FacesLook::Moves;
}

std::size_t applyGuard(const Guard& guard, const std::vector<PlaneFit>& fits, const double* original, double* moved,
                       const std::uint32_t* source, const std::uint32_t* target) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < fits.size(); ++i) {
        if (target[i] == kNoRow) continue;
        if (!std::isnan(fits[i].variation) && !failsGuard(guard, fits[i])) {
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
