// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/density_outliers.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include <Eigen/Eigenvalues>

#include "density_models.h"
#include "detail.h"
#include "neighbour_blocks.h"
#include "plane_fit.h"
#include "stage1.h"

namespace pco {

namespace {

constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;
// Share of a small component's neighbour entries that must lie inside it for it to be detached.
constexpr double kClosedGroupShare = 0.9;
// Surface variation λ0 / (λ0 + λ1 + λ2) below which a small component is what a scanner sees of a
// surface, kept: a line or a noisy plane scores a few thousandths, the visible half of a sphere
// sampled evenly across the line of sight 0.1 (variances 1/18 along it, 1/4 across), a ball of
// points up to 1/3.
constexpr double kMinGroupScatter = 0.1;
// A few points drawn from an isotropic normal distribution (a blob, as birds or insects) often lie that flat by
// chance, the fewer the more often. A small group counts as flat only when flatter than about 19 in 20 such blobs
// of its size (fewer pass above 6 points): below kBlobFlatnessScale (1 − √(kBlobFlatnessPoints / size))², never
// above kMinGroupScatter (tests/python/test_reference.py draws the blobs). A line or a noisy sheet scores far less.
constexpr double kBlobFlatnessScale = 0.3;
constexpr double kBlobFlatnessPoints = 3.9;
// 4 robust sigmas: measured best on the labelled benchmark (benchmarks/RESULTS.md).
constexpr double kAutomaticThresholdSigmas = 4.0;
// On noisy scans the surface's 99th percentile of pro lies 0.05 above its median
// (benchmarks/reading_the_paper.md); regular meshes have almost no spread and need the floor.
constexpr double kMinThresholdGap = 0.05;

/// The surface variation below which a small component of \p size points is flat (see kBlobFlatnessScale).
double flatGroupBound(std::size_t size) {
    const double gap = std::max(0.0, 1.0 - std::sqrt(kBlobFlatnessPoints / static_cast<double>(size)));
    return std::min(kMinGroupScatter, kBlobFlatnessScale * gap * gap);
}

double distance(const double* p, const double* q) {
    return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
}

double meanDistance(const double* dist, int k) {
    double sum = 0.0;
    for (int j = 0; j < k; ++j) sum += dist[j];
    return sum / k;
}

/// What a point looks like from the scanner: its spacing and the mean range difference to its
/// kSpacingNeighbors nearest, both over its range (radians; 0 at the viewpoint itself), whether its
/// nearest neighbours lie on a sheet along its line of sight (kVeilSheetNeighbors), and the smallest
/// angular step at which one of its k neighbours continues it (kVeilContinuationSteps).
struct SeenFromScanner {
    double spacing = 0.0;
    double radial_gap = 0.0;
    bool on_sheet = false;
    double continued_at = 0.0;
};

/// Whether the \p count nearest neighbours of \p s (at least 3) and \p s lie on a sheet whose normal is
/// nearly square to the line of sight \p along (unit), the two nearest not on opposite sides of \p s.
bool onSheetAlongSight(PointsView points, std::size_t s, const std::uint32_t* nearest, int count,
                       const Eigen::Vector3d& along) {
    static const double opposite = std::cos(kVeilLineDegrees * kRadiansPerDegree);
    const Eigen::Map<const Eigen::Vector3d> p(points.point(s));
    const Eigen::Vector3d first = Eigen::Map<const Eigen::Vector3d>(points.point(nearest[0])) - p;
    const Eigen::Vector3d second = Eigen::Map<const Eigen::Vector3d>(points.point(nearest[1])) - p;
    if (first.dot(second) < opposite * first.norm() * second.norm()) return false;
    detail::PlaneSums sums(points, s, detail::centroidOffset(points, s, nearest, count));
    sums.add(static_cast<std::uint32_t>(s));  // the point itself is on the sheet too
    for (int j = 0; j < count; ++j) sums.add(nearest[j]);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    const detail::LocalPlane plane = sums.plane(solver);
    return plane.eigenvalues(1) > kVeilSheetSpread * plane.eigenvalues(2) &&
           std::abs(plane.normal.dot(along)) < kVeilSheetCosine;
}

SeenFromScanner seenFromScanner(PointsView points, std::size_t s, const std::uint32_t* nearest, const double* dist,
                                int k, const std::array<double, 3>& viewpoint) {
    const double range = distance(points.point(s), viewpoint.data());
    if (!(range > 0.0)) return {};
    const int count = std::min(k, kSpacingNeighbors);
    const int sheet = std::min(k, kVeilSheetNeighbors);
    const Eigen::Map<const Eigen::Vector3d> station(viewpoint.data());
    const Eigen::Vector3d along = (Eigen::Map<const Eigen::Vector3d>(points.point(s)) - station) / range;
    // The range gap over the nearest count; a neighbour continues the point at the step where its ray (the
    // chord between the unit rays) lies within kVeilContinuationSteps and its range within kVeilRatio steps.
    double gap = 0.0, continued_at = std::numeric_limits<double>::infinity();
    for (int j = 0; j < k; ++j) {
        const Eigen::Vector3d ray = Eigen::Map<const Eigen::Vector3d>(points.point(nearest[j])) - station;
        const double neighbour_range = ray.norm();
        if (j < count) gap += std::abs(neighbour_range - range);
        if (!(neighbour_range > 0.0)) continue;
        continued_at = std::min(continued_at, std::max((ray / neighbour_range - along).norm() / kVeilContinuationSteps,
                                                       std::abs(neighbour_range - range) / range / kVeilRatio));
    }
    return {detail::nearestSpacing(dist, k) / range, gap / count / range,
            sheet >= 3 && onSheetAlongSight(points, s, nearest, sheet, along), continued_at};
}

/// Union-find with path halving; serial, so its result cannot depend on the thread count.
class DisjointSets {
public:
    explicit DisjointSets(std::size_t n) : parent_(n) {
        for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
    }
    std::uint32_t find(std::uint32_t i) {
        while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
        return i;
    }
    void unite(std::uint32_t a, std::uint32_t b) {
        a = find(a);
        b = find(b);
        if (a != b) parent_[std::max(a, b)] = std::min(a, b);
    }

private:
    std::vector<std::uint32_t> parent_;
};

/// The mean of \p count points from \p origin (\p mean) and the sum of their outer products about it.
Eigen::Matrix3d scatterAbout(PointsView points, const std::uint32_t* members, std::size_t count,
                             const Eigen::Vector3d& origin, Eigen::Vector3d& mean) {
    mean.setZero();
    for (std::size_t p = 0; p < count; ++p) mean += Eigen::Map<const Eigen::Vector3d>(points.point(members[p])) - origin;
    mean /= static_cast<double>(count);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (std::size_t p = 0; p < count; ++p) {
        const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(points.point(members[p])) - origin - mean;
        scatter.noalias() += d * d.transpose();
    }
    return scatter;
}

/// λ0 / (λ0 + λ1 + λ2) of the covariance of \p count points: 0 on a line or a plane, 1/3 for a ball
/// and for a stack of coincident points (no line or sheet either).
double surfaceVariation(PointsView points, const std::uint32_t* members, std::size_t count) {
    Eigen::Vector3d mean;
    const Eigen::Matrix3d covariance =
        scatterAbout(points, members, count, Eigen::Map<const Eigen::Vector3d>(points.point(members[0])), mean);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(covariance, Eigen::EigenvaluesOnly);  // closed form: run on nearly every point
    const Eigen::Vector3d& eigenvalues = solver.eigenvalues();
    const double sum = eigenvalues.sum();
    return sum > 0.0 ? eigenvalues(0) / sum : 1.0 / 3.0;
}

/// Of the \p count \p nearest neighbours of \p p (those \p counted, by position, where not null), how many lie
/// ahead of it and behind it within kLineDegrees of the line along the unit \p u.
struct LineSides {
    int ahead = 0;
    int behind = 0;
};
LineSides membersAlong(PointsView points, const Eigen::Vector3d& p, const std::uint32_t* nearest, int count,
                       const Eigen::Vector3d& u, const std::uint8_t* counted = nullptr) {
    static const double tan_sq = std::pow(std::tan(kLineDegrees * kRadiansPerDegree), 2);
    LineSides sides;
    for (int j = 0; j < count; ++j) {
        if (counted && !counted[nearest[j]]) continue;
        const Eigen::Vector3d offset = Eigen::Map<const Eigen::Vector3d>(points.point(nearest[j])) - p;
        const double along = offset.dot(u);
        if (offset.squaredNorm() - along * along > tan_sq * along * along) continue;
        sides.ahead += along > 0.0;
        sides.behind += along < 0.0;
    }
    return sides;
}

/// Whether the line along the unit \p u runs more than kLineSightDegrees from the line of sight \p sight (unit;
/// zero: none).
bool acrossSight(const Eigen::Vector3d& u, const Eigen::Vector3d& sight) {
    static const double sight_cosine = std::cos(kLineSightDegrees * kRadiansPerDegree);
    return std::abs(u.dot(sight)) <= sight_cosine;
}

/// Whether, seen from \p p, the line along the unit \p u holds kLineSideMembers or more of its \p count nearest
/// neighbours on each side (membersAlong) and runs across the line of \p sight (acrossSight).
bool lineAlong(PointsView points, const Eigen::Vector3d& p, const std::uint32_t* nearest, int count,
               const Eigen::Vector3d& u, const Eigen::Vector3d& sight) {
    if (!acrossSight(u, sight)) return false;
    const LineSides sides = membersAlong(points, p, nearest, count, u);
    return std::min(sides.ahead, sides.behind) >= kLineSideMembers;
}

Eigen::Vector3d sightTo(const Eigen::Vector3d& p, const std::array<double, 3>* viewpoint) {
    return viewpoint ? (p - Eigen::Map<const Eigen::Vector3d>(viewpoint->data())).normalized() : Eigen::Vector3d::Zero();
}

/// Whether \p s lies on a line through kLineSideMembers or more of its \p count nearest neighbours on each side
/// of it (lineAlong the line through one of them), seen from \p viewpoint (when not null).
bool onLine(PointsView points, std::size_t s, const std::uint32_t* nearest, int count,
            const std::array<double, 3>* viewpoint) {
    const Eigen::Map<const Eigen::Vector3d> p(points.point(s));
    const Eigen::Vector3d sight = sightTo(p, viewpoint);
    for (int c = 0; c < count; ++c) {
        const Eigen::Vector3d to = Eigen::Map<const Eigen::Vector3d>(points.point(nearest[c])) - p;
        if (to.squaredNorm() > 0.0 && lineAlong(points, p, nearest, count, to.normalized(), sight)) return true;
    }
    return false;
}

/// surfaceVariation of \p s with its \p count nearest neighbours; \p nearest has room for count + 1 members.
double surfaceVariationAround(PointsView points, std::uint32_t s, std::uint32_t* nearest, int count) {
    nearest[count] = s;
    return surfaceVariation(points, nearest, static_cast<std::size_t>(count) + 1);
}

/// Whether \p s and its \p count nearest neighbours (room for count + 1) fill a volume (kVolumeVariation) in
/// which fewer than kVolumeRemovedShare of them are \p removed.
bool inVolumeOfKept(PointsView points, std::uint32_t s, std::uint32_t* nearest, int count,
                    const std::vector<std::uint8_t>& removed) {
    int gone = 0;
    for (int j = 0; j < count; ++j) gone += removed[nearest[j]];
    return gone < kVolumeRemovedShare * count && surfaceVariationAround(points, s, nearest, count) > kVolumeVariation;
}

/// Whether \p s lies inside a volume of kept points, and whether that is the whole cloud's answer.
struct VolumeVerdict {
    bool inside = false;
    bool exact = true;
};

/// Whether \p s lies inside a volume of kept points: its \p count nearest neighbours (nearest first) fill a volume
/// (surface variation above kVolumeVariation), \p s lies within kInsideVolumeSigmas of their spread from their
/// centroid along each principal axis, fewer than kInsideVolumeRemovedShare of them are \p removed, and, given their
/// \p spacing (a lone point's test), its gap to the nearest is at most kInsideVolumeGapRatio times their median.
/// \p known (by position; null: all) says whose removed and spacing are the whole cloud's: the verdict is exact when
/// those alone decide it.
VolumeVerdict insideVolumeOfKept(PointsView points, std::uint32_t s, const std::uint32_t* nearest, int count,
                                 const std::vector<std::uint8_t>& removed, const std::vector<double>* spacing,
                                 const std::uint8_t* known) {
    if (count == 0) return {};
    Eigen::Vector3d mean;  // from s to the centroid
    const Eigen::Matrix3d covariance =
        scatterAbout(points, nearest, count, Eigen::Map<const Eigen::Vector3d>(points.point(s)), mean) /
        static_cast<double>(count);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    const Eigen::Vector3d spread = solver.eigenvalues();
    if (!(spread(0) > kVolumeVariation * spread.sum())) return {};
    const Eigen::Vector3d offset = solver.eigenvectors().transpose() * mean;
    for (int axis = 0; axis < 3; ++axis)
        if (offset(axis) * offset(axis) > kInsideVolumeSigmas * kInsideVolumeSigmas * spread(axis)) return {};
    int gone = 0, gone_known = 0, unknown = 0;
    for (int j = 0; j < count; ++j) {
        gone += removed[nearest[j]];
        if (known && !known[nearest[j]]) ++unknown;
        else gone_known += removed[nearest[j]];
    }
    const double limit = kInsideVolumeRemovedShare * count;
    if (gone_known >= limit) return {false, true};
    bool near = true;
    if (spacing) {
        std::vector<double> around(count);
        for (int j = 0; j < count; ++j) around[j] = (*spacing)[nearest[j]];
        near = distance(points.point(s), points.point(nearest[0])) <= kInsideVolumeGapRatio * detail::medianOf(around);
    }
    return {gone < limit && near, unknown == 0};
}

/// Calls \p visit(s, nearest, dist_sq, got) for each of the \p points (positions), in parallel, with its \p wanted
/// nearest neighbours (got of them, nearest first) and their squared distances.
template <class Visit>
void withNearest(const KnnIndex& index, const std::vector<std::uint32_t>& points, int wanted, int threads, Visit&& visit) {
    const long long count = static_cast<long long>(points.size());
#pragma omp parallel num_threads(threads)
    {
        std::vector<std::uint32_t> found(wanted + 1), scratch(wanted + 1);
        std::vector<double> dist_sq(wanted + 1), scratch_sq(wanted + 1);
#pragma omp for schedule(dynamic, 16)
        for (long long c = 0; c < count; ++c) {
            const std::uint32_t s = points[c];
            const int got = index.neighborsOfPosition(s, wanted, found.data(), dist_sq.data(), scratch.data(),
                                                      scratch_sq.data());
            visit(s, found.data(), dist_sq.data(), got);
        }
    }
}

/// Each point's ray (the unit vector from the viewpoint; 0 at the viewpoint itself) and range, by position, and an
/// index of the rays, whose caller's indices are the points' positions: a point's adjacent rays are its nearest.
struct SightLines {
    SightLines(PointsView points, const std::array<double, 3>& viewpoint)
        : range(points.size), rays(raysFrom(points, viewpoint, range)), index(PointsView{rays.data(), points.size}) {}
    std::vector<double> range;
    std::vector<double> rays;
    KnnIndex index;

private:
    static std::vector<double> raysFrom(PointsView points, const std::array<double, 3>& viewpoint,
                                        std::vector<double>& range) {
        std::vector<double> rays(3 * points.size, 0.0);
        for (std::size_t s = 0; s < points.size; ++s) {
            range[s] = distance(points.point(s), viewpoint.data());
            if (range[s] > 0.0)
                for (int c = 0; c < 3; ++c) rays[3 * s + c] = (points.point(s)[c] - viewpoint[c]) / range[s];
        }
        return rays;
    }
};

/// Of the positions \p wanted, those seen from the \p sight lines' viewpoint that no adjacent ray continues
/// (kVeilRay…): of their kVeilRayNeighbors nearest rays within kVeilContinuationSteps angular \p step s, none returns
/// within kVeilRayRangeSteps steps of their range (but the other of a lone pair, kVeilPairSteps), flat or in a
/// straight line with the next ray beyond. Only the wanted points' rays and their adjacent rays' are searched.
std::vector<std::uint32_t> uncontinuedByRays(const SightLines& sight, double step,
                                             const std::vector<std::uint32_t>& wanted, int threads) {
    const std::size_t n = sight.range.size();
    const int count = static_cast<int>(std::min<std::size_t>(kVeilRayNeighbors, n > 0 ? n - 1 : 0));
    if (count < 1 || wanted.empty()) return {};
    const std::vector<double>& rays = sight.rays;
    const std::vector<double>& range = sight.range;
    const KnnIndex& ray_index = sight.index;
    // The usable adjacent rays (seen, within reach) of the points searched, nearest first, a row each (kNoRay after
    // the last); row_of maps a position to its row.
    constexpr std::uint32_t kNoRay = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> row_of(n, kNoRay), searched, adjacent;
    const double reach_sq = kVeilContinuationSteps * step * kVeilContinuationSteps * step;
    const auto search = [&](const std::vector<std::uint32_t>& more) {
        const std::size_t first = searched.size();
        for (const std::uint32_t s : more)
            if (row_of[s] == kNoRay && range[s] > 0.0) {
                row_of[s] = static_cast<std::uint32_t>(searched.size());
                searched.push_back(s);
            }
        adjacent.resize(searched.size() * count, kNoRay);
        const long long total = static_cast<long long>(searched.size() - first);
#pragma omp parallel num_threads(threads)
        {
            std::vector<std::uint32_t> found(count), scratch(count + 1);
            std::vector<double> dist_sq(count), scratch_sq(count + 1);
#pragma omp for schedule(dynamic, 64)
            for (long long c = 0; c < total; ++c) {
                const std::size_t row = first + static_cast<std::size_t>(c);
                const int got = ray_index.neighborsOf(searched[row], count, found.data(), dist_sq.data(),
                                                      scratch.data(), scratch_sq.data());
                for (int j = 0, kept = 0; j < got; ++j)
                    if (dist_sq[j] <= reach_sq && range[found[j]] > 0.0) adjacent[row * count + kept++] = found[j];
            }
        }
    };
    search(wanted);
    std::vector<std::uint32_t> next;  // the wanted points' adjacent rays, whose own rays the straight line reads
    for (std::size_t entry = 0; entry < adjacent.size(); ++entry)
        if (adjacent[entry] != kNoRay) next.push_back(adjacent[entry]);
    search(next);
    const auto ray = [&](std::uint32_t s) { return Eigen::Map<const Eigen::Vector3d>(&rays[3 * s]); };
    // How many of s's adjacent rays return within `steps` steps (times its range) of its range; the last in *last
    // (when not null).
    const auto returnsWithin = [&](std::uint32_t s, double steps, std::uint32_t* last) {
        const double tolerance = steps * step * range[s];
        const std::uint32_t* row = &adjacent[static_cast<std::size_t>(row_of[s]) * count];
        int within = 0;
        for (int a = 0; a < count && row[a] != kNoRay; ++a)
            if (std::abs(range[row[a]] - range[s]) <= tolerance) {
                ++within;
                if (last) *last = row[a];
            }
        return within;
    };
    // Whether s is one of a lone pair between two surfaces: of its adjacent rays one only returns within
    // kVeilPairSteps steps of its range, and of that one's adjacent rays s only, and another returns farther.
    const auto lonePair = [&](std::uint32_t s) {
        std::uint32_t partner = kNoRay, back = kNoRay;
        if (!(returnsWithin(s, kVeilPairSteps, &partner) == 1 && row_of[partner] != kNoRay &&
              returnsWithin(partner, kVeilPairSteps, &back) == 1 && back == s))
            return false;
        const std::uint32_t* row = &adjacent[static_cast<std::size_t>(row_of[s]) * count];
        for (int a = 0; a < count && row[a] != kNoRay; ++a)
            if (range[row[a]] - range[s] > kVeilPairSteps * step * range[s]) return true;
        return false;
    };
    const auto continued = [&](std::uint32_t s) {
        const double tolerance = kVeilRayRangeSteps * step * range[s];
        const std::uint32_t* row = &adjacent[static_cast<std::size_t>(row_of[s]) * count];
        const int plain = returnsWithin(s, kVeilRayRangeSteps, nullptr);
        if (plain > 1 || (plain == 1 && !lonePair(s))) return true;
        for (int a = 0; a < count && row[a] != kNoRay; ++a) {
            const std::uint32_t q1 = row[a];
            const Eigen::Vector3d beyond = 2.0 * ray(q1) - ray(s);
            const std::uint32_t* after = &adjacent[static_cast<std::size_t>(row_of[q1]) * count];
            std::uint32_t q2 = kNoRay;
            double nearest_sq = std::numeric_limits<double>::infinity();
            for (int b = 0; b < count && after[b] != kNoRay; ++b) {
                const double gap_sq = (ray(after[b]) - beyond).squaredNorm();
                if (gap_sq < nearest_sq) {
                    nearest_sq = gap_sq;
                    q2 = after[b];
                }
            }
            if (q2 != kNoRay && std::sqrt(nearest_sq) <= kVeilRayAlignSteps * step &&
                std::abs(2.0 * range[q1] - range[q2] - range[s]) <= tolerance)
                return true;
        }
        return false;
    };
    std::vector<std::uint32_t> uncontinued;
    for (const std::uint32_t s : wanted)
        if (range[s] > 0.0 && !continued(s)) uncontinued.push_back(s);
    return uncontinued;
}

/// DensityResult::veil by position, from what each point looks like from the scanner (\p seen) along its \p sight
/// line and the cloud's angular \p step: a range gap over kVeilRatio steps (kVeilSheetRatio on a sheet along the
/// line of sight), or over kVeilUncontinuedRatio steps where no neighbour continues the point and it and its \p k
/// nearest neighbours lie nearly on a sheet or a line (kVeilUncontinuedFlatness) or few of them are continued
/// (kVeilVolumeContinuedShare), or, lying flatter (kVeilRayFlatness), where no adjacent ray continues it either
/// (uncontinuedByRays).
std::vector<std::uint8_t> veilPoints(const KnnIndex& index, const std::vector<SeenFromScanner>& seen,
                                     const SightLines& sight, double step, int k, int threads) {
    const std::size_t n = seen.size();
    std::vector<std::uint8_t> veil(n), by_neighbours(n);  // by_neighbours: no neighbour in space continues it
    std::vector<std::uint32_t> gapped;  // not veil by its range gap, but over kVeilUncontinuedRatio steps of it
    for (std::size_t s = 0; s < n; ++s) {
        const double steps = seen[s].on_sheet ? kVeilSheetRatio : kVeilRatio;
        veil[s] = seen[s].radial_gap > steps * step;
        if (veil[s] || !(seen[s].radial_gap > kVeilUncontinuedRatio * step)) continue;
        by_neighbours[s] = seen[s].continued_at > step;
        if (!by_neighbours[s]) gapped.push_back(static_cast<std::uint32_t>(s));
    }
    const PointsView points = index.orderedPoints();
    // Those no adjacent ray continues either take the flatter bound; a point flat enough for that is flat enough
    // for kVeilUncontinuedFlatness, so the ones no neighbour continues need no rays. One search for both.
    std::vector<std::uint32_t> by_flatness = uncontinuedByRays(sight, step, gapped, threads);
    for (std::size_t s = 0; s < n; ++s)
        if (by_neighbours[s]) by_flatness.push_back(static_cast<std::uint32_t>(s));
    const auto fewContinued = [&](const std::uint32_t* found, int got) {
        int continued = 0;
        for (int j = 0; j < got; ++j) continued += seen[found[j]].continued_at <= step;
        return continued < kVeilVolumeContinuedShare * got;
    };
    withNearest(index, by_flatness, k, threads, [&](std::uint32_t s, std::uint32_t* found, const double*, int got) {
        const double bound = by_neighbours[s] ? kVeilUncontinuedFlatness : kVeilRayFlatness;
        veil[s] = surfaceVariationAround(points, s, found, got) <= bound || (by_neighbours[s] && fewContinued(found, got));
    });
    return veil;
}

/// A neighbour's own nearest, as the line ends' tests read them, in one thread's buffers.
struct NeighbourLine {
    std::array<std::uint32_t, kLineNeighbors + 1> around, scratch;
    std::array<double, kLineNeighbors + 1> around_sq, scratch_sq;
    int got = 0;

    /// Finds the \p count nearest of \p q; in a window (\p exact not null) clears \p *exact unless they lie within
    /// q's \p margin (by position). Whether \p s is among them.
    bool holds(const KnnIndex& index, std::uint32_t q, int count, std::uint32_t s, const std::vector<double>& margin,
               std::uint8_t* exact) {
        got = index.neighborsOfPosition(q, count, around.data(), around_sq.data(), scratch.data(), scratch_sq.data());
        if (got == 0) return false;
        if (exact && !(std::sqrt(around_sq[got - 1]) < margin[q])) *exact = 0;
        return std::find(around.begin(), around.begin() + got, s) != around.begin() + got;
    }
};

/// Whether \p s, on no line itself, ends one: one of its \p count nearest neighbours (\p found) has \p s among its
/// own count nearest and lies on a line along the direction to \p s (lineAlong, seen from \p viewpoint when not
/// null). In a window (\p exact not null), \p *exact is cleared unless each neighbour's own nearest lay within its
/// \p margin (by position).
bool endsLine(const KnnIndex& index, std::uint32_t s, const std::uint32_t* found, int count,
              const std::array<double, 3>* viewpoint, const std::vector<double>& margin, std::uint8_t* exact) {
    const PointsView points = index.orderedPoints();
    const Eigen::Map<const Eigen::Vector3d> p(points.point(s));
    NeighbourLine line;
    for (int j = 0; j < count; ++j) {
        const std::uint32_t q = found[j];
        if (!line.holds(index, q, count, s, margin, exact)) continue;
        const Eigen::Map<const Eigen::Vector3d> from(points.point(q));
        const Eigen::Vector3d to = p - from;
        if (to.squaredNorm() > 0.0 &&
            lineAlong(points, from, line.around.data(), line.got, to.normalized(), sightTo(from, viewpoint)))
            return true;
    }
    return false;
}

/// What continuesKeptLine reads besides the points: the neighbours a \p line holds (kLineNeighbors, at most k), the
/// \p viewpoint (null: none), which points are \p kept by their density or a structure found before, and in a
/// window each point's \p margin and whether its kept flag is the whole cloud's (\p kept_exact; both empty outside
/// a window). All by position.
struct KeptLines {
    int line;
    const std::array<double, 3>* viewpoint;
    const std::vector<std::uint8_t>& kept;
    const std::vector<double>& margin;
    const std::vector<std::uint8_t>& kept_exact;
};

/// Whether \p s, on no line and ending none by its nearest (endsLine), continues a kept line: one of its \p count
/// nearest neighbours (\p found), kept, with \p s among its own line nearest, has kLineEndMembers kept points behind
/// it on the line towards \p s, across the line of sight (a wire's last point whose other points are not among its
/// nearest). In a window (\p exact not null), \p *exact is cleared unless each neighbour read had its own nearest
/// within its margin and, where the line behind it holds enough points by position alone, its kept flags are the
/// whole cloud's.
bool continuesKeptLine(const KnnIndex& index, std::uint32_t s, const std::uint32_t* found, int count,
                       const KeptLines& in, std::uint8_t* exact) {
    const PointsView points = index.orderedPoints();
    const Eigen::Map<const Eigen::Vector3d> p(points.point(s));
    NeighbourLine line;
    for (int j = 0; j < count; ++j) {
        const std::uint32_t q = found[j];
        const bool may_be_kept = in.kept[q] || (exact && !in.kept_exact[q]);
        if (!may_be_kept || !line.holds(index, q, in.line, s, in.margin, exact)) continue;
        const Eigen::Map<const Eigen::Vector3d> from(points.point(q));
        const Eigen::Vector3d to = p - from;
        if (to.squaredNorm() == 0.0) continue;
        const Eigen::Vector3d u = to.normalized();
        if (!acrossSight(u, sightTo(from, in.viewpoint))) continue;
        const std::uint32_t* around = line.around.data();
        if (membersAlong(points, from, around, line.got, u).behind < kLineEndMembers) continue;
        if (exact) {
            bool known = in.kept_exact[q];
            for (int a = 0; a < line.got; ++a) known = known && in.kept_exact[around[a]];
            if (!known) *exact = 0;
        }
        if (in.kept[q] && membersAlong(points, from, around, line.got, u, in.kept.data()).behind >= kLineEndMembers)
            return true;
    }
    return false;
}

/// DensityResult::structure by position: which of the \p scored points (empty: all) that \p threshold or the
/// \p veil test (empty: none) from \p viewpoint (null: none) removes lie on a line or end one, inside a volume of
/// kept points (their k nearest, with their \p spacing) or, veil points dense enough for \p threshold, in one. In
/// a window (\p margin by position, not empty), \p exact (by position, resized) is 0 where the line ends' test read
/// a neighbour's nearest beyond its margin, or the volume test a neighbour whose pro is not known exactly
/// (\p pro_exact) and that could change its verdict.
std::vector<std::uint8_t> keptStructure(const KnnIndex& index, const std::vector<double>& pro,
                                        const std::vector<std::uint8_t>& veil, const std::array<double, 3>* viewpoint,
                                        const std::vector<std::uint8_t>& scored, double threshold, int k, int threads,
                                        const std::vector<double>& spacing, const std::vector<double>& margin,
                                        const std::vector<std::uint8_t>& pro_exact, std::vector<std::uint8_t>& exact) {
    const PointsView points = index.orderedPoints();
    const std::size_t n = pro.size();
    std::vector<std::uint8_t> removed(n), structure(n);
    std::vector<std::uint32_t> candidates;
    for (std::size_t s = 0; s < n; ++s) {
        removed[s] = (scored.empty() || scored[s]) && (pro[s] >= threshold || (!veil.empty() && veil[s]));
        if (removed[s]) candidates.push_back(static_cast<std::uint32_t>(s));
    }
    const int line = std::min(k, kLineNeighbors);
    exact.assign(margin.empty() ? 0 : n, 1);
    withNearest(index, candidates, std::max(line, k), threads,
                [&](std::uint32_t s, std::uint32_t* found, const double*, int got) {
        structure[s] = onLine(points, s, found, std::min(got, line), viewpoint);
        if (structure[s]) return;
        const int around = std::min(got, k);
        structure[s] = !veil.empty() && veil[s] && pro[s] < threshold && inVolumeOfKept(points, s, found, around, removed);
        if (structure[s]) return;
        const VolumeVerdict verdict =
            insideVolumeOfKept(points, s, found, around, removed, &spacing, margin.empty() ? nullptr : pro_exact.data());
        structure[s] = verdict.inside;
        if (!margin.empty() && !verdict.exact) exact[s] = 0;
    });
    std::vector<std::uint32_t> ends;
    for (std::uint32_t s : candidates)
        if (!structure[s]) ends.push_back(s);
    withNearest(index, ends, line, threads, [&](std::uint32_t s, std::uint32_t* found, const double*, int got) {
        structure[s] = endsLine(index, s, found, got, viewpoint, margin, margin.empty() ? nullptr : &exact[s]);
    });
    // What the kept lines' test reads: kept by density or a structure above, and in a window whether that is exact
    // (the whole cloud's pro and verdicts above).
    std::vector<std::uint32_t> rest;
    for (std::uint32_t s : ends)
        if (!structure[s]) rest.push_back(s);
    std::vector<std::uint8_t> kept(n), kept_exact(margin.empty() ? 0 : n);
    for (std::size_t s = 0; s < n; ++s) kept[s] = !removed[s] || structure[s];
    for (std::size_t s = 0; s < kept_exact.size(); ++s)
        kept_exact[s] = (scored.empty() || scored[s]) && pro_exact[s] && exact[s];
    const KeptLines lines{line, viewpoint, kept, margin, kept_exact};
    withNearest(index, rest, std::max(line, k), threads,
                [&](std::uint32_t s, std::uint32_t* found, const double*, int got) {
        structure[s] = continuesKeptLine(index, s, found, got, lines, margin.empty() ? nullptr : &exact[s]);
    });
    return structure;
}

/// Which of the \p candidates (positions) lie on the near side of a volume of kept points seen along their \p sight
/// lines (kNearSide…), given which points are \p removed, their \p spacing and the angular \p step: a flag by
/// position.
std::vector<std::uint8_t> onNearSideOfKept(const KnnIndex& index, const SightLines& sight, double step,
                                           const std::vector<std::uint8_t>& removed,
                                           const std::vector<std::uint32_t>& candidates,
                                           const std::vector<double>& spacing, int k, int threads) {
    const PointsView points = index.orderedPoints();
    const std::size_t n = removed.size();
    std::vector<std::uint8_t> near_side(n, 0);
    const int rays = static_cast<int>(std::min<std::size_t>(kVeilRayNeighbors, n > 0 ? n - 1 : 0));
    const double reach_sq = kVeilContinuationSteps * step * kVeilContinuationSteps * step;
    // Nothing in front: at least two adjacent rays, none returning more than kNearSideSteps steps nearer.
    std::vector<std::uint32_t> unhidden;
    {
        std::vector<std::uint32_t> found(rays), scratch(rays + 1);
        std::vector<double> dist_sq(rays), scratch_sq(rays + 1);
        for (const std::uint32_t s : candidates) {
            const double range = sight.range[s];
            if (!(range > 0.0) || rays < 2) continue;
            const int got = sight.index.neighborsOf(s, rays, found.data(), dist_sq.data(), scratch.data(),
                                                    scratch_sq.data());
            int adjacent = 0;
            bool hidden = false;
            for (int j = 0; j < got; ++j) {
                if (!(dist_sq[j] <= reach_sq) || !(sight.range[found[j]] > 0.0)) continue;
                ++adjacent;
                hidden = hidden || sight.range[found[j]] < range - kNearSideSteps * step * range;
            }
            if (adjacent >= 2 && !hidden) unhidden.push_back(s);
        }
    }
    withNearest(index, unhidden, k, threads,
                [&](std::uint32_t s, std::uint32_t* found, const double* dist_sq, int got) {
        if (got < 1) return;
        int gone = 0;
        double kept_gap = std::numeric_limits<double>::infinity();
        std::vector<double> around(got);
        for (int j = 0; j < got; ++j) {
            gone += removed[found[j]];
            if (!removed[found[j]] && !std::isfinite(kept_gap)) kept_gap = std::sqrt(dist_sq[j]);
            around[j] = spacing[found[j]];
        }
        if (!(gone < kNearSideRemovedShare * got)) return;
        const double typical = detail::medianOf(around);
        if (!(std::sqrt(dist_sq[0]) <= kInsideVolumeGapRatio * typical && kept_gap <= kNearSideKeptGapRatio * typical))
            return;
        const Eigen::Map<const Eigen::Vector3d> ray(&sight.rays[3 * s]);
        Eigen::Vector3d mean;  // from s to the centroid
        const Eigen::Map<const Eigen::Vector3d> p(points.point(s));
        const Eigen::Matrix3d scatter = scatterAbout(points, found, got, p, mean);
        if (!(mean.dot(ray) > 0.0)) return;
        // Across the ray: the spread and the centroid's offset projected on the plane square to it.
        const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - ray * ray.transpose();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(across * scatter * across /
                                                                    static_cast<double>(got));
        const Eigen::Vector3d offset = solver.eigenvectors().transpose() * (across * mean);
        for (int axis = 1; axis < 3; ++axis)
            if (offset(axis) * offset(axis) > kNearSideSigmas * kNearSideSigmas * solver.eigenvalues()(axis)) return;
        near_side[s] = 1;
    });
    return near_side;
}

/// DensityResult::among_strays by position: which of the \p scored points (empty: all) that their density keeps
/// (pro below \p threshold) and that lie in no \p flat_group fill a volume with their \p m nearest (rows of \p neighbors, stride
/// \p stored) and have at least kStrayCompanyShare of their k neighbours removed by their density (\p dense 0
/// where scored), on no line; in up to kStrayCompanyRounds rounds, each counting the previous round's strays as
/// removed. In a window (\p dense_exact set: whether each
/// point's \p dense is the whole cloud's; \p group_exact: its group's, empty for all), \p exact (by position, resized)
/// is 0 for the points it decides whose verdict the \p dense or verdicts not known exactly could change, and \p unseen
/// marks those of them that read, directly or through a neighbour's verdict, a point without pro (a neighbour-only
/// point).
std::vector<std::uint8_t> amongStrays(const KnnIndex& index, const std::vector<std::uint32_t>& neighbors, int stored,
                                      int m, const std::vector<std::uint8_t>& dense,
                                      const std::vector<std::uint8_t>& scored,
                                      const std::vector<std::uint8_t>& flat_group, const std::vector<double>& pro,
                                      double threshold, const std::array<double, 3>* viewpoint, int k, int threads,
                                      const std::vector<std::uint8_t>& dense_exact,
                                      const std::vector<std::uint8_t>& group_exact, std::vector<std::uint8_t>& exact,
                                      std::vector<std::uint8_t>& unseen) {
    exact.assign(dense_exact.empty() ? 0 : pro.size(), 1);
    unseen.assign(exact.size(), 0);
    const PointsView points = index.orderedPoints();
    const std::size_t n = pro.size();
    std::vector<std::uint8_t> strays(n);  // first: which points fill a volume with their m nearest
#pragma omp parallel num_threads(threads)
    {
        std::vector<std::uint32_t> nearest(m + 1);
#pragma omp for schedule(static)
        for (long long s = 0; s < static_cast<long long>(n); ++s) {
            if (!(scored.empty() || scored[s]) || !(pro[s] < threshold) || flat_group[s]) continue;
            std::copy_n(&neighbors[s * stored], m, nearest.begin());
            strays[s] = surfaceVariationAround(points, static_cast<std::uint32_t>(s), nearest.data(), m) >=
                        kStrayCompanyVariation;
        }
    }
    std::vector<std::uint32_t> candidates;
    for (std::size_t s = 0; s < n; ++s)
        if (strays[s]) candidates.push_back(static_cast<std::uint32_t>(s));
    const bool window = !dense_exact.empty();
    const int line = std::min(k, kLineNeighbors);
    const auto hasPro = [&](std::uint32_t q) { return scored.empty() || scored[q]; };
    // A candidate's verdict in a round: strays (the last round's, with the removed by density) among its neighbours.
    // In a window it is exact when the neighbours whose verdicts are not known exactly (\p known) could not change
    // it, and unseen when they could and one of them has no pro or read one (\p through).
    const auto judge = [&](std::uint32_t s, const std::uint32_t* found, int got, const std::vector<std::uint8_t>& known,
                           const std::vector<std::uint8_t>& through) {
        int removed = 0, removed_known = 0, unknown = 0;
        bool via_unseen = false;
        for (int j = 0; j < got; ++j) {
            const std::uint32_t q = found[j];
            const bool gone = hasPro(q) && (!dense[q] || strays[q]);
            removed += gone;
            if (!window) continue;
            if (hasPro(q) && known[q]) {
                removed_known += gone;
            } else {
                ++unknown;
                via_unseen = via_unseen || !hasPro(q) || (!through.empty() && through[q]);
            }
        }
        const double needed = kStrayCompanyShare * got;
        if (window) {
            exact[s] = removed_known >= needed || removed_known + unknown < needed;
            unseen[s] = !exact[s] && via_unseen;
        }
        return removed >= needed && !onLine(points, s, found, std::min(got, line), viewpoint);
    };
    std::fill(strays.begin(), strays.end(), 0);
    // The first round, keeping each candidate's neighbours for the later ones.
    std::vector<std::uint32_t> rows(candidates.size() * static_cast<std::size_t>(k));
    std::vector<int> counts(candidates.size());
    std::vector<std::uint8_t> now(candidates.size());
    withNearest(index, candidates, k, threads, [&](std::uint32_t s, std::uint32_t* found, const double*, int got) {
        const std::size_t c = std::lower_bound(candidates.begin(), candidates.end(), s) - candidates.begin();
        std::copy_n(found, got, &rows[c * k]);
        counts[c] = got;
        now[c] = judge(s, found, got, dense_exact, {});
    });
    std::vector<std::uint8_t> known(window ? n : 0), through(window ? n : 0);
    for (int round = 0;; ++round) {
        bool grew = false;
        for (std::size_t c = 0; c < candidates.size(); ++c)
            if (now[c]) strays[candidates[c]] = grew = true;
        // A window's verdicts read their neighbours' exactness each round, grown or not.
        if (round + 1 == kStrayCompanyRounds || (!grew && !window)) break;
        for (std::size_t s = 0; s < known.size(); ++s) {  // whether s's verdict so far is the whole cloud's
            known[s] = dense_exact[s] && exact[s] && !unseen[s] && (group_exact.empty() || group_exact[s]);
            through[s] = unseen[s];
        }
#pragma omp parallel for num_threads(threads) schedule(dynamic, 64)
        for (long long c = 0; c < static_cast<long long>(candidates.size()); ++c)
            now[c] = !strays[candidates[c]] && judge(candidates[c], &rows[c * k], counts[c], known, through);
    }
    return strays;
}

/// What the neighbour graph and the attachment of small groups read of each point, by position.
struct PointFacts {
    const std::vector<double>& spacing;       ///< as the links measure it
    const std::vector<std::uint8_t>& dense;   ///< kept by its density (pro below the δ), 0 where not scored
    const std::vector<std::uint8_t>& scored;  ///< has a pro (empty: every point)
    const std::vector<double>& margin;             ///< empty for a whole cloud
    /// In a window: whether its spacing and its first m neighbours are the whole cloud's (found within its margin).
    const std::vector<std::uint8_t>& spacing_exact;
    const std::vector<std::uint8_t>& dense_exact;  ///< in a window: whether its dense is the whole cloud's
};

/// What the attachment reads of each component, by root.
struct ComponentRoles {
    const std::vector<std::uint8_t>& kept_anyway;  ///< at least min_component_size points, or the largest
    const std::vector<std::uint8_t>& complete;     ///< in a window: all its links seen
};

/// Which small groups lie near a kept part (kGroupAttachFactor), by sets of component roots.
struct GroupAttachment {
    DisjointSets sets;                    ///< roots joined by attachments
    std::vector<std::uint8_t> set_kept;   ///< by set root: holds a component kept anyway
    std::vector<std::uint8_t> set_exact;  ///< by set root, in a window: every decision in it is the whole cloud's
    /// In a window, by root: kept through attachments that are the whole cloud's (made by a complete group's
    /// point that read within its margin), a chain that points beyond the window cannot cut.
    std::vector<std::uint8_t> kept_exactly;
    std::vector<double> reach;            ///< in a window: how far each point's search for outside points looked
    explicit GroupAttachment(std::size_t n) : sets(n), set_kept(n, 0), set_exact(n, 1) {}
};

/// Joins each apart group of at least kMinSeekingGroup points (\p apart, roots) to the component of each of
/// its points' nearest outside point when that point is dense, lies within kGroupAttachFactor times the
/// smaller of the two spacings, is sampled about as densely (kAttachedSpacingRatio) or lies in a component kept
/// anyway, and its component has at least kMinAttachedGroup points. A set so joined is kept
/// when it holds a component kept anyway: the strays around a blob, or sparse outliers next to it, are no part of
/// the scene to attach to. In a window a set is
/// exact when each decision's search for outside points lay within the seeker's margin, what it read of them
/// (their pro, the spacing of the one it attaches to, whether the parts it passed over are complete) is the
/// whole cloud's and every component in the set is complete; a kept one also when the attachments that are
/// exact alone reach a component kept anyway.
GroupAttachment attachGroups(const KnnIndex& index, const std::vector<std::uint32_t>& apart,
                             const std::vector<std::uint32_t>& root, const std::vector<std::uint32_t>& start,
                             const std::vector<std::uint32_t>& members, const PointFacts& in,
                             const ComponentRoles& roles, int threads) {
    const std::size_t n = root.size();
    const bool window = !in.margin.empty();
    GroupAttachment out(n);
    DisjointSets exact_sets(window ? n : 0);  // roots joined by the attachments that are the whole cloud's
    if (window) out.reach.assign(n, 0.0);
    std::vector<std::uint8_t> attachment_seen(window ? n : 0, 1);  // by group root: what it read lay within margins
    auto size = [&](std::uint32_t r) { return static_cast<std::size_t>(start[r + 1] - start[r]); };
    // The members that look for their nearest outside point, with their group's root.
    std::vector<std::uint32_t> seekers, seeker_root;
    for (std::uint32_t r : apart)
        if (size(r) >= static_cast<std::size_t>(kMinSeekingGroup) && size(r) < n)
            for (std::uint32_t p = start[r]; p < start[r + 1]; ++p) {
                seekers.push_back(members[p]);
                seeker_root.push_back(r);
            }
    constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
    constexpr int candidates = kAttachOutsideCandidates;
    // Each seeker's nearest outside points, nearest first (kNone where fewer were found), and their distances.
    std::vector<std::uint32_t> outside(seekers.size() * candidates, kNone);
    std::vector<double> gap(seekers.size() * candidates, 0.0);
    const long long count = static_cast<long long>(seekers.size());
#pragma omp parallel num_threads(threads)
    {
        std::vector<std::uint32_t> found, scratch;
        std::vector<double> dist_sq, scratch_sq;
#pragma omp for schedule(dynamic, 16)
        for (long long q = 0; q < count; ++q) {
            const std::uint32_t r = seeker_root[q];
            // Its other members and the candidates beyond them.
            const int k = static_cast<int>(std::min(size(r) - 1 + candidates, n - 1));
            found.resize(k);
            scratch.resize(k + 1);
            dist_sq.resize(k);
            scratch_sq.resize(k + 1);
            const int got = index.neighborsOfPosition(seekers[q], k, found.data(), dist_sq.data(), scratch.data(),
                                                      scratch_sq.data());
            for (int j = 0, c = 0; j < got && c < candidates; ++j)
                if (root[found[j]] != r) {
                    outside[q * candidates + c] = found[j];
                    gap[q * candidates + c] = std::sqrt(dist_sq[j]);
                    ++c;
                }
        }
    }
    for (std::size_t q = 0; q < seekers.size(); ++q) {
        const std::uint32_t s = seekers[q], group = seeker_root[q];
        // What the decision reads, in this order and only as far as needed: the outside points within reach,
        // nearest first, and their pro, up to the first one dense in a part of kMinAttachedGroup points or
        // more (a neighbour-only point of a window has no pro, perhaps no spacing); then that one's spacing.
        std::uint32_t other = kNone;
        double other_gap = 0.0, looked = 0.0;
        bool seen = true;  // in a window: all it read is the whole cloud's (its own search is checked below)
        for (int c = 0; c < candidates; ++c) {
            const std::uint32_t o = outside[q * candidates + c];
            if (o == kNone) {  // the cloud, or the window, ran out of points
                seen = false;
                break;
            }
            const double g = gap[q * candidates + c];
            looked = std::max(looked, g);
            if (!(g <= kGroupAttachFactor * in.spacing[s])) break;
            if (!(in.scored.empty() || in.scored[o])) {
                seen = false;
                break;
            }
            if (window && !in.dense_exact[o]) seen = false;
            if (in.dense[o] && size(root[o]) >= static_cast<std::size_t>(kMinAttachedGroup)) {
                if (window && !in.spacing_exact[o]) seen = false;
                other = o;
                other_gap = g;
                break;
            }
            if (in.dense[o] && !roles.complete[root[o]]) seen = false;  // beyond the window, its part may be larger
        }
        bool as_dense = false, kept_part = false;
        if (other != kNone) {
            as_dense = in.spacing[other] <= kAttachedSpacingRatio * in.spacing[s];
            kept_part = roles.kept_anyway[root[other]];
            // Beyond the window, a part smaller here may be kept anyway.
            if (window && !as_dense && !kept_part && !roles.complete[root[other]]) seen = false;
        }
        const bool exact_here = window && seen && looked < in.margin[s] && roles.complete[group];
        if (window) {
            out.reach[s] = std::max(out.reach[s], looked);
            if (!seen || !(looked < in.margin[s])) attachment_seen[group] = 0;
        }
        if (other != kNone && other_gap <= kGroupAttachFactor * in.spacing[other] && (as_dense || kept_part)) {
            out.sets.unite(group, root[other]);
            if (exact_here) exact_sets.unite(group, root[other]);
        }
    }
    // Per set: kept when it holds a component kept anyway, inexact when any of its pieces is.
    std::vector<std::uint8_t> exact_set_kept(window ? n : 0, 0);
    for (std::uint32_t r = 0; r < n; ++r) {
        if (size(r) == 0) continue;
        const std::uint32_t set = out.sets.find(r);
        if (roles.kept_anyway[r]) out.set_kept[set] = 1;
        if (!window) continue;
        if (!(attachment_seen[r] && roles.complete[r])) out.set_exact[set] = 0;
        if (roles.kept_anyway[r]) exact_set_kept[exact_sets.find(r)] = 1;
    }
    if (window) {
        out.kept_exactly.assign(n, 0);
        for (std::uint32_t r = 0; r < n; ++r) out.kept_exactly[r] = size(r) > 0 && exact_set_kept[exact_sets.find(r)];
    }
    return out;
}

/// Whether \p s lies on the sheet of the first \p wanted dense points among its \p count \p nearest
/// (detail::onDenseSurface, their largest spacing the scale), and whether that is the whole cloud's answer: \p known
/// (by position; null: all) says whose dense and spacing are. \p sheet is scratch.
VolumeVerdict onSheetOfDense(PointsView points, std::uint32_t s, const std::uint32_t* nearest, int count, int wanted,
                             const PointFacts& in, const std::uint8_t* known, std::vector<std::uint32_t>& sheet) {
    VolumeVerdict verdict;
    sheet.clear();
    double scale = 0.0;
    for (int j = 0; j < count && static_cast<int>(sheet.size()) < wanted; ++j) {
        const std::uint32_t o = nearest[j];
        if (known && !(known[o] && in.spacing_exact[o])) verdict.exact = false;
        if (!in.dense[o]) continue;
        sheet.push_back(o);
        scale = std::max(scale, in.spacing[o]);
    }
    verdict.inside = detail::onDenseSurface(points, s, sheet.data(), static_cast<int>(sheet.size()), scale);
    return verdict;
}

/// By root of the \p apart groups (roots; \p root, \p start, \p members as the components are grouped): whether
/// at least half the members of a group lie among their \p k nearest outside the group so: inside a volume of kept
/// points (insideVolumeOfKept, what is not dense counting as removed), leaves of a tree canopy that the graph's
/// links split off; for a group of fewer than kMinAttachedGroup points, as for a lone point (its gap to the nearest
/// within kInsideVolumeGapRatio of their spacings: a stray between a crown and the ground lies farther), or on the
/// sheet of the first
/// k / kSurroundingsRankDivisor dense ones (detail::onDenseSurface, their largest spacing the scale), a lone point
/// in a void of a surface's sampling (pco/types.h, after kInsideVolumeGapRatio). In a window,
/// \p exact (by root, resized) is 0 where a member's search reached its margin or read a point whose dense is not
/// the whole cloud's, and \p reach (by position) grows to how far each member's search looked.
std::vector<std::uint8_t> groupsInsideVolume(const KnnIndex& index, const std::vector<std::uint32_t>& apart,
                                             const std::vector<std::uint32_t>& root,
                                             const std::vector<std::uint32_t>& start,
                                             const std::vector<std::uint32_t>& members, const PointFacts& in, int k,
                                             int threads, std::vector<std::uint8_t>& exact, std::vector<double>& reach) {
    const std::size_t n = root.size();
    const bool window = !in.margin.empty();
    std::vector<std::uint8_t> removed(n), known(window ? n : 0), known_spacing(window ? n : 0), inside_point(n, 0),
        inside(n, 0);
    for (std::size_t s = 0; s < n; ++s) {
        const bool scored = in.scored.empty() || in.scored[s];
        removed[s] = scored && !in.dense[s];
        if (!window) continue;
        known[s] = scored && in.dense_exact[s];
        known_spacing[s] = known[s] && in.spacing_exact[s];
    }
    std::vector<std::uint32_t> seekers;
    for (std::uint32_t r : apart) seekers.insert(seekers.end(), &members[start[r]], &members[start[r + 1]]);
    const int sheet_points = std::max(1, k / kSurroundingsRankDivisor);
    std::vector<std::uint8_t> seen(window ? n : 0, 1);  // by position: what its search read is the whole cloud's
    const PointsView points = index.orderedPoints();
    const long long count = static_cast<long long>(seekers.size());
#pragma omp parallel num_threads(threads)
    {
        std::vector<std::uint32_t> found, scratch, outside, sheet;
        std::vector<double> dist_sq, scratch_sq;
#pragma omp for schedule(dynamic, 16)
        for (long long q = 0; q < count; ++q) {
            // Its k nearest outside its group: the group's own points are no surroundings.
            const std::uint32_t s = seekers[q], r = root[s];
            const int wanted = static_cast<int>(std::min<std::size_t>(k + (start[r + 1] - start[r]) - 1, n - 1));
            found.resize(wanted);
            scratch.resize(wanted + 1);
            dist_sq.resize(wanted);
            scratch_sq.resize(wanted + 1);
            const int got = index.neighborsOfPosition(s, wanted, found.data(), dist_sq.data(), scratch.data(),
                                                      scratch_sq.data());
            outside.clear();
            double looked = 0.0;
            for (int j = 0; j < got && static_cast<int>(outside.size()) < k; ++j)
                if (root[found[j]] != r) {
                    outside.push_back(found[j]);
                    looked = std::sqrt(dist_sq[j]);
                }
            const int around = static_cast<int>(outside.size());
            // A group of a few points is judged as a lone point is: near its neighbours, or on their sheet.
            const bool few = start[r + 1] - start[r] < static_cast<std::uint32_t>(kMinAttachedGroup);
            VolumeVerdict verdict = insideVolumeOfKept(points, s, outside.data(), around, removed,
                                                       few ? &in.spacing : nullptr,
                                                       window ? (few ? known_spacing : known).data() : nullptr);
            if (few) {
                const VolumeVerdict on_sheet = onSheetOfDense(points, s, outside.data(), around, sheet_points, in,
                                                              window ? known.data() : nullptr, sheet);
                verdict = {verdict.inside || on_sheet.inside, verdict.exact && on_sheet.exact};
            }
            inside_point[s] = verdict.inside;
            if (!window) continue;
            reach[s] = std::max(reach[s], looked);
            seen[s] = verdict.exact && around == k && looked < in.margin[s];
        }
    }
    exact.assign(window ? n : 0, 1);
    for (std::uint32_t r : apart) {
        std::size_t count = 0;
        for (std::uint32_t p = start[r]; p < start[r + 1]; ++p) {
            count += inside_point[members[p]];
            if (window && !seen[members[p]]) exact[r] = 0;
        }
        inside[r] = count > 0 && 2 * count >= start[r + 1] - start[r];
    }
    return inside;
}

/// The small detached components (see DensityResult) and, in a window, which points' group test is exact.
struct Components {
    std::vector<std::uint8_t> detached;
    /// 1 for the points of a small component (fewer than min_component_size points, at least 4) that lies on a
    /// line or a sheet (below flatGroupBound): what a scanner sees of a small or far object, spared the
    /// among-strays test.
    std::vector<std::uint8_t> flat_group;
    std::vector<std::uint8_t> exact;  ///< in a window only
    std::vector<double> search_reach;  ///< in a window only: how far each point's search for outside points looked
    std::size_t largest = 0;          ///< points in the largest component
};

/// A neighbour graph's components, grouped by root with a counting sort (roots are component minima).
struct Grouping {
    std::vector<std::uint32_t> root, start, members;  ///< by point, by root (offsets into members), by component
    std::size_t largest = 0;                           ///< the largest component's root
    std::size_t size(std::size_t r) const { return start[r + 1] - start[r]; }
};

/// The components of the graph whose links are bit j of \p links[i] for point i's j-th neighbour (row i of
/// \p neighbors, stride \p stored). Among equally large components the one holding the lowest input index counts
/// as the largest, so that the answer does not depend on the points' order in the index.
Grouping groupLinks(const std::vector<std::uint8_t>& links, const std::vector<std::uint32_t>& neighbors, int stored,
                    int m, const std::vector<std::uint32_t>& input_index) {
    const std::size_t n = links.size();
    DisjointSets sets(n);
    for (std::size_t i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j)
            if (links[i] >> j & 1u) sets.unite(static_cast<std::uint32_t>(i), neighbors[i * stored + j]);
    Grouping g;
    g.root.resize(n);
    g.start.assign(n + 1, 0);
    g.members.resize(n);
    for (std::size_t i = 0; i < n; ++i) ++g.start[(g.root[i] = sets.find(static_cast<std::uint32_t>(i))) + 1];
    for (std::size_t r = 0; r < n; ++r) g.start[r + 1] += g.start[r];
    {
        std::vector<std::uint32_t> next(g.start.begin(), g.start.end() - 1);
        for (std::size_t i = 0; i < n; ++i) g.members[next[g.root[i]]++] = static_cast<std::uint32_t>(i);
    }
    auto lowestInputIndex = [&](std::size_t r) {
        std::uint32_t lowest = std::numeric_limits<std::uint32_t>::max();
        for (std::uint32_t p = g.start[r]; p < g.start[r + 1]; ++p) lowest = std::min(lowest, input_index[g.members[p]]);
        return lowest;
    };
    std::uint32_t largest_lowest = n ? lowestInputIndex(0) : 0;
    for (std::size_t r = 1; r < n; ++r) {
        const std::size_t size = g.size(r), largest_size = g.size(g.largest);
        if (size < largest_size || size == 0) continue;
        const std::uint32_t lowest = lowestInputIndex(r);
        if (size > largest_size || lowest < largest_lowest) {
            g.largest = r;
            largest_lowest = lowest;
        }
    }
    return g;
}

/// Finds the components of the neighbour graph and marks those detached from the largest one.
/// Row i of \p neighbors (stride \p stored) starts with point i's first m neighbours; \p spacing
/// is its distance to the m-th (d̄_i if that is 0); \p input_index is its index in the caller's cloud.
/// The group test's graph links dense points only (a point its density removes is linked to none and left to
/// its density); the flat groups the among-strays test spares are read on the graph with links whatever the
/// density (uniform strays link into one large part there, whose dense blobs the among-strays test then judges).
/// \p margin (by position) is set in a window: a point's links are exact when its own spacing, dense and row
/// and those of its m neighbours are the whole cloud's (PointFacts::spacing_exact, dense_exact), a link is
/// kept only when one of its ends is exact (so every kept link is one of the whole cloud's), a
/// component of at least min_component_size points is then part of a large one, and a smaller one is
/// exact when all its points are. The largest is not spared there (the cloud's may lie outside).
/// \p has_row (empty: all) tells which points' rows are known: a context point no visited point needed
/// has none, and no links. A small group that stands apart and fills a volume is detached unless it is
/// attached to a kept part (attachGroups) or lies inside a volume of kept points or, under kMinAttachedGroup
/// points, on a sheet of dense ones (groupsInsideVolume, over the \p k nearest of its members).
Components detachedComponents(const KnnIndex& index, const std::vector<std::uint32_t>& neighbors, int stored, int m,
                              int k, const PointFacts& in, const std::vector<std::uint32_t>& input_index,
                              int min_component_size, const std::vector<std::uint8_t>& has_row, int threads) {
    static_assert(kGraphNeighbors <= 8, "one bit per graph neighbour in a byte");
    const PointsView points = index.orderedPoints();
    const std::size_t n = points.size;
    const long long count = static_cast<long long>(n);
    const bool window = !in.margin.empty();
    const std::vector<double>& spacing = in.spacing;
    Components out;
    // In a window, by position: whether the point's links are the whole cloud's, in the graph over all points
    // and in the one over dense points.
    std::vector<std::uint8_t> exact_all(window ? n : 0), exact_dense(window ? n : 0);
    if (window) {
#pragma omp parallel for num_threads(threads) schedule(static)
        for (long long i = 0; i < count; ++i) {
            const std::uint32_t* mine = &neighbors[static_cast<std::size_t>(i) * stored];
            bool exact = in.spacing_exact[i];  // 0 for a point without a row
            bool dense_exact = in.dense_exact[i];
            for (int j = 0; j < m && exact; ++j) {
                exact = in.spacing_exact[mine[j]];
                dense_exact = dense_exact && in.dense_exact[mine[j]];
            }
            exact_all[i] = exact;
            exact_dense[i] = exact && dense_exact;
        }
    }
    // Which of its first m neighbours each point links to, in each graph: in parallel, as it dominates.
    std::vector<std::uint8_t> links_all(n, 0), links_dense(n, 0);
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long long i = 0; i < count; ++i) {
        const std::uint32_t* mine = &neighbors[static_cast<std::size_t>(i) * stored];
        std::uint8_t all = 0, dense = 0;
        for (int j = 0; j < m && (has_row.empty() || has_row[i]); ++j) {
            const std::uint32_t other = mine[j];
            if (!has_row.empty() && !has_row[other]) continue;
            const double d = distance(points.point(i), points.point(other));
            const std::uint32_t* theirs = &neighbors[static_cast<std::size_t>(other) * stored];
            const bool mutual = std::find(theirs, theirs + m, static_cast<std::uint32_t>(i)) != theirs + m;
            if (d != 0.0 && !(mutual && d <= kGraphLinkFactor * std::min(spacing[i], spacing[other]))) continue;
            const std::uint8_t bit = static_cast<std::uint8_t>(1u << j);
            if (!window || exact_all[i] || exact_all[other]) all |= bit;
            // exact_dense[other] covers i's dense only when i is in its row (not so for coincident points).
            if (in.dense[i] && in.dense[other] &&
                (!window || exact_dense[i] || (exact_dense[other] && in.dense_exact[i])))
                dense |= bit;
        }
        links_all[i] = all;
        links_dense[i] = dense;
    }
    const Grouping any = groupLinks(links_all, neighbors, stored, m, input_index);
    const Grouping groups = groupLinks(links_dense, neighbors, stored, m, input_index);
    const std::vector<std::uint32_t>&root = groups.root, &start = groups.start, &members = groups.members;
    const std::size_t largest = groups.largest;

    out.detached.assign(n, 0);
    out.flat_group.assign(n, 0);
    out.largest = groups.size(largest);
    if (window) out.exact.assign(n, 1);
    auto small = [&](const Grouping& g, std::size_t r) {
        const std::size_t size = g.size(r);
        return size > 0 && !(r == g.largest && !window) && size < static_cast<std::size_t>(min_component_size);
    };
    auto flat = [&](const Grouping& g, std::size_t r) {  // on a line or a sheet for its size
        const std::size_t size = g.size(r);
        return size >= 4 && surfaceVariation(points, &g.members[g.start[r]], size) < flatGroupBound(size);
    };
    // In a window: whether all of a small group's links are seen; if not, its points' results are not exact.
    auto complete = [&](const Grouping& g, std::size_t r, const std::vector<std::uint8_t>& exact) {
        bool seen = true;
        for (std::uint32_t p = g.start[r]; p < g.start[r + 1] && seen; ++p) seen = exact[g.members[p]];
        if (!seen)
            for (std::uint32_t p = g.start[r]; p < g.start[r + 1]; ++p) out.exact[g.members[p]] = 0;
        return seen;
    };
    for (std::size_t r = 0; r < n; ++r) {
        if (!small(any, r)) continue;
        if (window) complete(any, r, exact_all);
        if (flat(any, r))
            for (std::uint32_t p = any.start[r]; p < any.start[r + 1]; ++p) out.flat_group[any.members[p]] = 1;
    }
    // A small group is detached only when it stands apart (its points' nearest neighbours lie in
    // it) and fills a volume. A fragment of a surface that the links split off has neighbours in the
    // rest of the surface; a scan row seen at a grazing angle, a piece of wire or a far object's few
    // points lie on a line or a sheet: they stay.
    std::vector<std::uint32_t> apart;              // roots of the small groups that stand apart and fill a volume
    std::vector<std::uint8_t> group_complete(n, 1);  // by root, in a window: all the component's links seen
    for (std::size_t r = 0; r < n; ++r) {
        if (!small(groups, r)) continue;
        if (window) group_complete[r] = complete(groups, r, exact_dense);
        if (!in.dense[members[start[r]]]) continue;  // a point removed by its density links to none
        if (flat(groups, r)) continue;
        const std::size_t size = groups.size(r);
        const int checked = static_cast<int>(std::min<std::size_t>(m, size - 1));
        std::size_t inside = 0;
        for (std::uint32_t p = start[r]; p < start[r + 1]; ++p)
            for (int j = 0; j < checked; ++j) inside += root[neighbors[members[p] * stored + j]] == r;
        if (inside < kClosedGroupShare * static_cast<double>(size * checked)) continue;
        apart.push_back(static_cast<std::uint32_t>(r));
    }
    std::vector<std::uint8_t> kept_anyway(n, 0);  // by root
    for (std::size_t r = 0; r < n; ++r)
        kept_anyway[r] =
            start[r + 1] - start[r] >= static_cast<std::size_t>(min_component_size) || (r == largest && !window);
    GroupAttachment attachment =
        attachGroups(index, apart, root, start, members, in, ComponentRoles{kept_anyway, group_complete}, threads);
    std::vector<std::uint8_t> inside_exact;
    const std::vector<std::uint8_t> inside =
        groupsInsideVolume(index, apart, root, start, members, in, k, threads, inside_exact, attachment.reach);
    for (std::uint32_t r : apart) {
        const std::uint32_t set = attachment.sets.find(r);
        if (window && !attachment.kept_exactly[r] && !(attachment.set_exact[set] && inside_exact[r]))
            for (std::uint32_t p = start[r]; p < start[r + 1]; ++p) out.exact[members[p]] = 0;
        if (attachment.set_kept[set] || inside[r]) continue;
        for (std::uint32_t p = start[r]; p < start[r + 1]; ++p) out.detached[members[p]] = 1;
    }
    if (window) out.search_reach = std::move(attachment.reach);
    return out;
}

/// What stage 1 computes from each point's neighbours: the model's statistic and score, the
/// spacing the group test links by, the view from the scanner, and the first neighbours kept for
/// the graph and for stage 2.
class Stage1Visitor : public detail::NeighbourVisitor {
    const DensityParams& params_;
    PointsView points_;
    detail::DensityModel& model_;
    int k_, m_, stored_;
    detail::Stage1Output& out_;

public:
    /// \p margin (by position; empty: a whole cloud) and \p role (by position; empty: all own): WindowRole,
    /// kNeighbourPoint for the points that serve as neighbours only.
    Stage1Visitor(const DensityParams& params, PointsView points, detail::DensityModel& model, int stored,
                  const std::vector<double>& margin, const std::vector<std::uint8_t>& role, detail::Stage1Output& out)
        : params_(params), points_(points), model_(model), k_(params.k_neighbors),
          m_(std::min(params.k_neighbors, kGraphNeighbors)), stored_(stored), out_(out), margin_(margin), role_(role),
          own(points.size, -1.0), spacing(points.size), seen(params.use_viewpoint ? points.size : 0),
          reach(margin.size(), std::numeric_limits<double>::infinity()), statistic_exact(margin.size(), 0),
          spacing_exact(margin.size(), 0), pro_exact(margin.size(), 0) {}

private:
    const std::vector<double>& margin_;
    const std::vector<std::uint8_t>& role_;

    /// In a window: records how far the search from \p s looked (its k neighbours' distances \p dist) and
    /// whether its statistic and its spacing read within its margin.
    void judgeSearch(std::size_t s, const double* dist) {
        if (margin_.empty()) return;
        reach[s] = dist[k_ - 1];
        statistic_exact[s] = dist[model_.measuredFrom(k_) - 1] < margin_[s];
        spacing_exact[s] = (dist[m_ - 1] > 0.0 ? dist[m_ - 1] : dist[k_ - 1]) < margin_[s];
    }

public:

    /// Off during the sweep that only gathers the statistics for a cloud-wide reduction.
    bool scoring = true;
    std::vector<double> own;              // the model's statistic of each point; −1 until known
    std::vector<double> spacing;          // distance to the m-th neighbour (d̄_i if that is 0)
    std::vector<SeenFromScanner> seen;
    // In a window, by point: how far its own search looked (infinite until searched); whether its statistic,
    // its spacing and row, and its pro (its k neighbours and their statistics) are the whole cloud's.
    std::vector<double> reach;
    std::vector<std::uint8_t> statistic_exact, spacing_exact, pro_exact;

    void visit(std::size_t s, const std::uint32_t* positions, const double* dist) override {
        own[s] = model_.statistic(dist, k_);
        spacing[s] = dist[m_ - 1] > 0.0 ? dist[m_ - 1] : meanDistance(dist, k_);
        if (params_.use_viewpoint) seen[s] = seenFromScanner(points_, s, positions, dist, k_, params_.viewpoint);
        judgeSearch(s, dist);
        if (!margin_.empty()) pro_exact[s] = reach[s] < margin_[s];  // what finish reads is added there
        std::copy(positions, positions + stored_, &out_.neighbors[s * stored_]);
        if (scoring && !model_.fromNeighbours()) out_.density.probability[s] = model_.probability(dist, k_, own[s], nullptr);
    }
    // With neighbour-only points, their rows are kept when they are measured (the graph reads them).
    bool finishesFromNeighbours() const override { return scoring && (model_.fromNeighbours() || !role_.empty()); }
    bool wanted(std::size_t s) const override { return role_.empty() || role_[s] != kNeighbourPoint; }
    bool measured(std::size_t s) const override { return own[s] >= 0.0; }
    void measure(std::size_t s, const std::uint32_t* positions, const double* dist) override {
        own[s] = model_.statistic(dist, k_);
        judgeSearch(s, dist);
        if (role_.empty()) return;
        spacing[s] = dist[m_ - 1] > 0.0 ? dist[m_ - 1] : meanDistance(dist, k_);
        std::copy(positions, positions + stored_, &out_.neighbors[s * stored_]);
    }
    void finish(std::size_t s, const std::uint32_t* positions, double* scratch) override {
        if (!model_.fromNeighbours()) return;  // scored in visit; finished only for the context's rows
        double* around = scratch;  // the neighbours' statistics
        double* dist = scratch + k_;
        for (int j = 0; j < k_; ++j) around[j] = own[positions[j]];
        for (int j = 0; j < k_ && !margin_.empty(); ++j)
            pro_exact[s] = pro_exact[s] && statistic_exact[positions[j]];
        const int counted = model_.counted(k_);
        for (int j = 0; j < counted; ++j) dist[j] = distance(points_.point(s), points_.point(positions[j]));
        double pro = model_.probability(dist, k_, own[s], around);
        const int dense_count = model_.denseNeighbours(k_);
        if (dense_count > 0 && pro >= kDenseSurfaceCandidate) {
            const double scale = model_.denseScale(around, k_);
            std::vector<std::uint32_t> dense;
            dense.reserve(dense_count);
            for (int j = 0; j < k_ && static_cast<int>(dense.size()) < dense_count; ++j)
                if (own[positions[j]] <= scale) dense.push_back(positions[j]);
            if (detail::onDenseSurface(points_, s, dense.data(), static_cast<int>(dense.size()), scale))
                pro = detail::probabilityFromDistances(dist, counted, own[s]);
        }
        out_.density.probability[s] = pro;
    }
};

/// The station estimated from kViewpointSamplePoints of the index's points, spread evenly over the caller's
/// order, and their nearest gaps.
ViewpointEstimate estimateStation(const KnnIndex& index, int threads) {
    const std::size_t n = index.size();
    const std::size_t m = std::min<std::size_t>(n, kViewpointSamplePoints);
    const std::vector<std::uint32_t>& order = index.spatialOrder();
    std::vector<std::uint8_t> sampled(n);
    for (std::size_t j = 0; j < m; ++j) sampled[j * n / m] = 1;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> chosen;  // (caller index, position)
    chosen.reserve(m);
    for (std::size_t s = 0; s < n; ++s)
        if (sampled[order[s]]) chosen.emplace_back(order[s], static_cast<std::uint32_t>(s));
    std::sort(chosen.begin(), chosen.end());
    const PointsView ordered = index.orderedPoints();
    std::vector<double> xyz(3 * chosen.size()), gaps(chosen.size());
    std::uint32_t nearest[2], scratch[2];
    double dist_sq[2], scratch_dist[2];
    for (std::size_t j = 0; j < chosen.size(); ++j) {
        const std::uint32_t s = chosen[j].second;
        std::copy(ordered.point(s), ordered.point(s) + 3, &xyz[3 * j]);
        gaps[j] = index.neighborsOfPosition(s, 1, nearest, dist_sq, scratch, scratch_dist) > 0 ? std::sqrt(dist_sq[0]) : 0.0;
    }
    return estimateViewpoint({xyz.data(), chosen.size()}, gaps.data(), threads);
}

}  // namespace

namespace detail {

Stage1Output runStage1(const DensityParams& requested, const KnnIndex& index, int stored, double threshold,
                       const ProgressFn& progress, int progress_begin, int progress_end, const double* margin,
                       const std::uint8_t* role, std::size_t block_points) {
    Stage1Output out;
    DensityParams params = requested;  // with the estimated station, when one is found
    if (!margin && !params.use_viewpoint && params.estimate_viewpoint && index.size() > 1) {
        out.density.viewpoint_estimate = estimateStation(index, detail::threadCount(params.num_threads));
        if (out.density.viewpoint_estimate.found) {
            params.use_viewpoint = true;
            params.viewpoint = out.density.viewpoint_estimate.position;
        }
    }
    const PointsView points = index.orderedPoints();
    const std::size_t n = points.size;
    const int k = params.k_neighbors;
    const int m = std::min(k, kGraphNeighbors);
    const int threads = threadCount(params.num_threads);
    const std::unique_ptr<DensityModel> model = makeDensityModel(params.density_scale);
    std::vector<double> margin_by_position(margin ? n : 0);
    for (std::size_t s = 0; s < margin_by_position.size(); ++s) margin_by_position[s] = margin[index.spatialOrder()[s]];
    std::vector<std::uint8_t> role_by_position(margin && role ? n : 0);
    for (std::size_t s = 0; s < role_by_position.size(); ++s) role_by_position[s] = role[index.spatialOrder()[s]];

    out.stored = std::min(k, std::max(stored, m));
    out.neighbors.resize(n * out.stored);
    out.density.probability.resize(n);
    Stage1Visitor visitor(params, points, *model, out.stored, margin_by_position, role_by_position, out);
    // A model that reduces over the cloud needs every statistic before the first score: a first
    // sweep gathers them, a second one searches again and scores.
    const int sweeps = model->reducesOverCloud() ? 2 : 1;
    const int span = (progress_end - progress_begin) * 9 / 10;  // the graph takes the rest
    for (int sweep = 0; sweep < sweeps; ++sweep) {
        visitor.scoring = sweep == sweeps - 1;
        Progress pass(progress, n, progress_begin + span * sweep / sweeps, progress_begin + span * (sweep + 1) / sweeps);
        visitNeighbourBlocks(index, k, block_points ? block_points : blockPoints(n, k), threads, pass, visitor);
        pass.throwIfCancelled();
        if (!visitor.scoring) model->reduce(visitor.own);
    }
    const std::vector<double>& pro = out.density.probability;
    out.threshold = threshold > 0.0 ? threshold : automaticThreshold(pro, params.density_scale);
    Components components;
    std::vector<std::uint8_t> has_row(role_by_position.size()), scored(role_by_position.size()), dense(n);
    for (std::size_t s = 0; s < has_row.size(); ++s) {
        has_row[s] = visitor.measured(s);
        scored[s] = visitor.wanted(s);
    }
    std::unique_ptr<SightLines> sight;
    if (params.use_viewpoint) {
        // Serial, so that the step does not depend on the thread count.
        std::vector<double> spacings(n);
        for (std::size_t s = 0; s < n; ++s) spacings[s] = visitor.seen[s].spacing;
        out.density.angular_step = detail::medianOf(spacings);
        sight = std::make_unique<SightLines>(points, params.viewpoint);
        out.density.veil = veilPoints(index, visitor.seen, *sight, out.density.angular_step, k, threads);
    }
    // In a window, by position: whether dense (below) is the whole cloud's, its pro and structure test both.
    std::vector<std::uint8_t>& dense_exact = visitor.pro_exact;
    if (params.density_scale == DensityScale::Surroundings) {
        std::vector<std::uint8_t> structure_exact;
        out.density.structure = keptStructure(index, pro, out.density.veil,
                                              params.use_viewpoint ? &params.viewpoint : nullptr, scored,
                                              out.threshold, k, threads, visitor.spacing, margin_by_position,
                                              visitor.pro_exact, structure_exact);
        for (std::size_t s = 0; s < structure_exact.size(); ++s) dense_exact[s] = dense_exact[s] && structure_exact[s];
    }
    for (std::size_t s = 0; s < n; ++s)
        dense[s] = (scored.empty() || scored[s]) &&
                   (pro[s] < out.threshold || (!out.density.structure.empty() && out.density.structure[s]));
    if (params.min_component_size > 0)
        components = detachedComponents(index, out.neighbors, out.stored, m, k,
                                        {visitor.spacing, dense, scored, margin_by_position, visitor.spacing_exact,
                                         dense_exact},
                                        index.spatialOrder(), params.min_component_size, has_row, threads);
    // In a window: whether the share of strays around each point is the whole cloud's, and where it read a
    // point without pro.
    std::vector<std::uint8_t> company_exact, company_unseen;
    if (params.density_scale == DensityScale::Surroundings && params.min_component_size > 0)
        out.density.among_strays = amongStrays(index, out.neighbors, out.stored, m, dense, scored,
                                               components.flat_group, pro, out.threshold,
                                               params.use_viewpoint ? &params.viewpoint : nullptr, k, threads,
                                               dense_exact, components.exact, company_exact, company_unseen);
    out.density.detached = params.min_component_size > 0 ? std::move(components.detached) : std::vector<std::uint8_t>(n, 0);
    out.density.largest_component = components.largest;
    if (sight && !out.density.structure.empty()) {
        // What the rules above remove, and which of it (not the strays) may lie on the near side of kept points.
        const std::vector<OutlierReason> reasons = outlierReasons(out.density, out.threshold);
        std::vector<std::uint8_t> removed(n);
        std::vector<std::uint32_t> candidates;
        for (std::size_t s = 0; s < n; ++s) {
            removed[s] = reasons[s] != OutlierReason::Kept;
            if (removed[s] && reasons[s] != OutlierReason::AmongStrays)
                candidates.push_back(static_cast<std::uint32_t>(s));
        }
        const std::vector<std::uint8_t> near_side =
            onNearSideOfKept(index, *sight, out.density.angular_step, removed, candidates, visitor.spacing, k, threads);
        for (std::size_t s = 0; s < n; ++s) out.density.structure[s] = out.density.structure[s] || near_side[s];
    }
    if (margin) {
        out.density.pro_exact.assign(n, 0);
        out.density.group_exact.assign(n, 1);
        out.density.reach = std::move(visitor.reach);
        for (std::size_t s = 0; s < n; ++s) {
            if (!role_by_position.empty() && role_by_position[s] == kNeighbourPoint) {
                out.density.group_exact[s] = 0;
                continue;
            }
            out.density.pro_exact[s] = dense_exact[s] && (company_exact.empty() || company_exact[s]);
            if (!company_unseen.empty() && company_unseen[s]) out.density.group_exact[s] = 0;
            if (components.exact.empty()) continue;
            out.density.group_exact[s] = out.density.group_exact[s] && components.exact[s];
            out.density.reach[s] = std::max(out.density.reach[s], components.search_reach[s]);
        }
    }
    report(progress, progress_end);
    return out;
}

}  // namespace detail

namespace {

/// Stage 1 over a whole cloud or a window, small groups attaching to what \p threshold keeps (0: automatic),
/// in the caller's order.
Stage1Selection selectOn(PointsView points, const DensityParams& params, double threshold, const ProgressFn& progress) {
    const std::size_t n = points.size;
    if (n == 0) return {{}, threshold > 0.0 ? threshold : automaticThreshold({}, params.density_scale), {}};
    requireDensityParams("localDensity", params, n);
    if (points.margin) requireLocalModel("localDensity", params);
    detail::report(progress, 0);
    const KnnIndex index(points);
    detail::report(progress, detail::kIndexPercent);
    const detail::Stage1Output by_position = detail::runStage1(params, index, kGraphNeighbors, threshold, progress,
                                                               detail::kIndexPercent, 100, points.margin, points.role);
    return {detail::toCallerOrder(by_position.density, index), by_position.threshold, {}};
}

}  // namespace

DensityResult localDensity(PointsView points, const DensityParams& params, const ProgressFn& progress) {
    return selectOn(points, params, 0.0, progress).density;
}

double automaticThreshold(const std::vector<double>& probabilities, DensityScale scale) {
    if (scale == DensityScale::Surroundings) return 1.0 - std::exp(-kSurroundingsRatio);
    if (probabilities.empty()) return 1.0;
    std::vector<double> values(probabilities);
    const double center = detail::medianOf(values);
    std::vector<double> deviation(probabilities.size());
    for (std::size_t i = 0; i < probabilities.size(); ++i) deviation[i] = std::abs(probabilities[i] - center);
    // The floor keeps clouds with little spread (regular meshes, MAD 0) from losing their tail.
    const double spread =
        std::max(kAutomaticThresholdSigmas * detail::kMadToSigma * detail::medianOf(deviation), kMinThresholdGap);
    return std::min(1.0, center + spread);
}

void requireThreshold(const char* function, double threshold) {
    if (!(threshold >= 0.0 && threshold <= 1.0))
        throw std::invalid_argument(std::string(function) + ": prob_threshold must be in [0, 1] (0 = automatic), got " +
                                    std::to_string(threshold));
}

void requireLocalModel(const char* function, const DensityParams& params) {
    if (params.density_scale == DensityScale::Global || params.use_viewpoint)
        throw std::invalid_argument(std::string(function) + ": a window of a larger cloud (tile) needs a local "
                                    "density scale and no viewpoint (both are set over the whole cloud)");
}

void requireDensityParams(const char* function, const DensityParams& params, std::size_t n) {
    detail::requireK(function, params.k_neighbors, 1, n);
    if (params.min_component_size < 0)
        throw std::invalid_argument(std::string(function) + ": min_component_size must be >= 0, got " +
                                    std::to_string(params.min_component_size));
    if (params.use_viewpoint)
        for (double c : params.viewpoint)
            if (!std::isfinite(c)) throw std::invalid_argument(std::string(function) + ": the viewpoint must be finite");
}

Stage1Selection selectOutliers(PointsView points, const DensityParams& params, double requested_threshold,
                               const ProgressFn& progress) {
    requireThreshold("selectOutliers", requested_threshold);
    Stage1Selection out = selectOn(points, params, requested_threshold, progress);
    out.reasons = outlierReasons(out.density, out.threshold);
    return out;
}

std::vector<OutlierReason> outlierReasons(const DensityResult& result, double threshold) {
    const std::size_t n = result.probability.size();
    std::vector<OutlierReason> reasons(n, OutlierReason::Kept);
    for (std::size_t i = 0; i < n; ++i) {
        if (i < result.structure.size() && result.structure[i])
            continue;
        if (result.probability[i] >= threshold)
            reasons[i] = OutlierReason::Sparse;
        else if (i < result.veil.size() && result.veil[i])
            reasons[i] = OutlierReason::Veil;
        else if (i < result.among_strays.size() && result.among_strays[i])
            reasons[i] = OutlierReason::AmongStrays;
        else if (i < result.detached.size() && result.detached[i])
            reasons[i] = OutlierReason::SmallGroup;
    }
    return reasons;
}

std::vector<std::uint8_t> exactReasons(const DensityResult& result, const std::vector<OutlierReason>& reasons) {
    std::vector<std::uint8_t> exact(result.pro_exact.size());
    for (std::size_t i = 0; i < exact.size(); ++i)
        exact[i] = result.pro_exact[i] && (result.group_exact[i] || reasons[i] == OutlierReason::Sparse);
    return exact;
}

std::vector<std::uint8_t> removedMask(const std::vector<OutlierReason>& reasons) {
    std::vector<std::uint8_t> mask(reasons.size());
    for (std::size_t i = 0; i < reasons.size(); ++i) mask[i] = reasons[i] != OutlierReason::Kept ? 1 : 0;
    return mask;
}

std::vector<double> outlierScore(const DensityResult& result, const std::vector<OutlierReason>& reasons) {
    std::vector<double> score = result.probability;
    for (std::size_t i = 0; i < score.size(); ++i)
        if (reasons[i] != OutlierReason::Kept && reasons[i] != OutlierReason::Sparse) score[i] = 1.0;
    return score;
}

std::vector<std::uint8_t> outlierMask(const DensityResult& result, double threshold) {
    return removedMask(outlierReasons(result, threshold));
}

}  // namespace pco
