// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/two_stage.h"

#include <algorithm>
#include <cmath>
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
    // rows, and one block of neighbour lists. Output: the kept coordinates. Measured 284–310 B per
    // point at k = 50 with three plane scales and the second look, 100 k to 20 M points (benchmarks/RESULTS.md).
    const std::size_t per_point = 24 + 8 + 4 + 8 + 2 * 8 + 8 + 3 + 3 * 4 + 4 * static_cast<std::size_t>(std::max(stored, 1)) + 24;
    const int k = std::max(density.k_neighbors, 1);
    const std::size_t block = detail::blockPoints(n, k) * 4 * static_cast<std::size_t>(k);
    // Spacing and gap, a copy, flags; the nearest rays' test: rays, ranges, their index (coordinates, Morton order
    // both ways, nanoflann's permutation and nodes) and a row number each (the few rows searched are not counted).
    const std::size_t rays = 24 + 8 + 24 + 8 + 4 + 4 + 4;
    const std::size_t veil = density.use_viewpoint || density.estimate_viewpoint ? 3 * 8 + 1 + rays : 0;
    const std::size_t guard = project ? 4 + sizeof(detail::PlaneFit) + 8 : 0;  // each position's kept row, plane fit, a variation copy
    // The among-strays test keeps the k neighbours, their count and a verdict of the points it judges: 10–15 % of
    // the points of the labelled benchmark's clouds, up to a third on the scanner benchmark's; counted for a third.
    const std::size_t company = density.min_component_size > 0 ? (4 * static_cast<std::size_t>(k) + 4 + 1) / 3 : 0;
    return n * (per_point + veil + guard + company) + block + (1u << 20);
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
    // In a window, by position: 1 where the neighbours' surfaces a kept point was checked against are the whole cloud's.
    std::vector<std::uint8_t> surfaces_exact(window ? n : 0, 1);
    for (std::size_t s = 0; s < fitted.size(); ++s) fitted[s] = !points.role || points.role[order[s]] == kOwnPoint;
    result.reasons = detail::toCallerOrder(reasons, index);
    result.outliers = detail::toCallerOrder(removed, index);

    std::vector<std::uint32_t> kept_row(n, detail::kNoRow);  // input index -> row in kept_xyz
    const std::size_t kept = n - static_cast<std::size_t>(std::count(removed.begin(), removed.end(), 1));
    result.kept_xyz.resize(3 * kept);
    for (std::size_t i = 0, row = 0; i < n; ++i) {
        if (result.outliers[i]) continue;
        kept_row[i] = static_cast<std::uint32_t>(row);
        std::copy(points.point(i), points.point(i) + 3, &result.kept_xyz[3 * row++]);
    }
    // Stage 2's passes run by position and keep their fits so: a point's neighbours' fits lie nearby in memory.
    std::vector<std::uint32_t> out_row(project ? n : 0);  // position -> row in kept_xyz (kNoRow: removed)
    for (std::size_t s = 0; s < out_row.size(); ++s) out_row[s] = kept_row[order[s]];
    if (project) {
        if (static_cast<std::size_t>(plane.k_neighbors) + 1 > kept)
            throw std::invalid_argument(std::string(name) + ": only " + std::to_string(kept) +
                                        " points remain after stage 1, fewer than plane_k_neighbors + 1 = " +
                                        std::to_string(plane.k_neighbors + 1));
        // The neighbours the widest plane reads, of the kept points other than the point itself.
        const int k = detail::planeNeighbours(plane, kept);
        const long long count = static_cast<long long>(n);
        detail::Progress pass(progress, n, 70, plane.thin_parts ? 95 : 100);
        std::vector<detail::PlaneFit> fits(n);  // by position
        // Writes position s's \p nearest_count (at most k) nearest kept points (the kept ones among stage 1's sorted
        // neighbours, or, when too many of those were removed, among ever wider searches of the full cloud) to chosen;
        // returns whether, in a window, every point nearer than its k-th is one whose stage 1 is exact (so
        // kept or not as in the whole cloud).
        struct Buffers {
            std::vector<std::uint32_t> wide, scratch;
            std::vector<double> wide_dist_sq, scratch_dist_sq;
        };
        const auto keptNeighbours = [&](std::size_t s, std::uint32_t* chosen, Buffers& buffers, int nearest_count) {
            const std::uint32_t* row = &stage1.neighbors[s * stage1.stored];
            bool known = true;
            int found = 0;
            for (int j = 0; j < stage1.stored && found < nearest_count; ++j) {
                if (window) known = known && exact_stage1[row[j]];
                if (!removed[row[j]]) chosen[found++] = row[j];
            }
            for (std::size_t wanted = 2 * stage1.stored; found < nearest_count; wanted *= 2) {
                const int width = static_cast<int>(std::min(wanted, n - 1));
                buffers.wide.resize(width);
                buffers.wide_dist_sq.resize(width);
                buffers.scratch.resize(width + 1);
                buffers.scratch_dist_sq.resize(width + 1);
                const int got = index.neighborsOfPosition(s, width, buffers.wide.data(), buffers.wide_dist_sq.data(),
                                                          buffers.scratch.data(), buffers.scratch_dist_sq.data());
                found = 0;
                known = true;
                for (int j = 0; j < got && found < nearest_count; ++j) {
                    if (window) known = known && exact_stage1[buffers.wide[j]];
                    if (!removed[buffers.wide[j]]) chosen[found++] = buffers.wide[j];
                }
            }
            return known;
        };
        // Fits position s's plane on its k nearest kept points, writing its move (if any) to out; returns whether, in
        // a window, the plane is the whole cloud's: its kept neighbours are, and lie within its margin.
        const auto fitKept = [&](std::size_t s, std::uint32_t* chosen, Buffers& buffers,
                                 Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver, double* out) {
            const bool known = keptNeighbours(s, chosen, buffers, k);
            fits[s] = detail::fitAndProject(ordered, s, chosen, k, plane, solver, out);
            if (!window) return false;
            const double reach = (Eigen::Map<const Eigen::Vector3d>(ordered.point(chosen[k - 1])) -
                                  Eigen::Map<const Eigen::Vector3d>(ordered.point(s))).norm();
            return known && reach < points.margin[order[s]];
        };
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads))
        {
            std::vector<std::uint32_t> chosen(k);
            Buffers buffers;
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
#pragma omp for schedule(dynamic, 256)
            for (long long s = 0; s < count; ++s) {
                if (!pass.advance() || removed[s]) continue;
                if (window && !fitted[s]) continue;
                const bool exact = fitKept(s, chosen.data(), buffers, solver, &result.kept_xyz[3 * out_row[s]]);
                if (window) plane_exact[s] = exact;
            }
        }
        pass.throwIfCancelled();
        if (plane.neighbour_surfaces) {
            // The kept points their own fit leaves in place, against their neighbours' surfaces (ontoNeighbourSurfaces);
            // in a window, the kept neighbours that are not its own points are fitted for it first.
            const int reads = std::min(plane.k_neighbors, k);
            const auto fitOf = [&](std::size_t s) { return &fits[s]; };
            const auto stays = [&](std::size_t s) {
                if (removed[s] || (window && !fitted[s])) return false;
                const detail::PlaneFit& fit = *fitOf(s);
                return !std::isnan(fit.variation) && !fit.off_plane;
            };
            std::vector<std::uint8_t> fit_exact(plane_exact);
            if (window) {
                std::vector<std::uint8_t> needed(n, 0);
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads))
                {
                    std::vector<std::uint32_t> chosen(k), mine;
                    Buffers buffers;
#pragma omp for schedule(dynamic, 256) nowait
                    for (long long s = 0; s < count; ++s) {
                        if (!stays(s)) continue;
                        keptNeighbours(s, chosen.data(), buffers, reads);
                        for (int j = 0; j < reads; ++j)
                            if (!fitted[chosen[j]]) mine.push_back(chosen[j]);
                    }
#pragma omp critical
                    for (const std::uint32_t position : mine) needed[position] = 1;
                }
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads))
                {
                    std::vector<std::uint32_t> chosen(k);
                    Buffers buffers;
                    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
                    double unused[3];  // a neighbour's own move is not the window's to make
#pragma omp for schedule(dynamic, 256)
                    for (long long s = 0; s < count; ++s) {
                        if (!needed[s]) continue;
                        fit_exact[s] = fitKept(s, chosen.data(), buffers, solver, unused);
                        fitOf(s)->off_plane = false;
                    }
                }
            }
            std::vector<std::uint8_t> onto(n, 0);  // by position
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads))
            {
                std::vector<std::uint32_t> chosen(k);
                Buffers buffers;
#pragma omp for schedule(dynamic, 256)
                for (long long s = 0; s < count; ++s) {
                    if (!stays(s)) continue;
                    keptNeighbours(s, chosen.data(), buffers, reads);
                    for (int j = 0; window && j < reads; ++j) surfaces_exact[s] &= fit_exact[chosen[j]];
                    onto[s] = detail::ontoNeighbourSurfaces(ordered, s, fits[s], chosen.data(), reads, fitOf,
                                                            &result.kept_xyz[3 * out_row[s]]);
                }
            }
            for (std::size_t s = 0; s < n; ++s)
                if (onto[s]) fitOf(s)->off_plane = true;
        }
        if (plane.thin_parts) {
            // The points a fit moves, against the faces of a thin part around them (ontoThinPartFace).
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads))
            {
                std::vector<std::uint32_t> chosen(k);
                Buffers buffers;
                detail::FacesScratch scratch;
#pragma omp for schedule(dynamic, 256)
                for (long long s = 0; s < count; ++s) {
                    if (removed[s] || (window && !fitted[s]) || !fits[s].off_plane) continue;
                    keptNeighbours(s, chosen.data(), buffers, k);
                    const detail::FacesLook look =
                        detail::ontoThinPartFace(ordered, s, chosen.data(), k, fits[s].neighbours,
                                                 plane.min_deviation_sigmas, scratch, &result.kept_xyz[3 * out_row[s]]);
                    if (look == detail::FacesLook::Stays) fits[s].off_plane = false;
                }
            }
        }
        const detail::Guard guard = window ? detail::Guard{} : detail::guardFor(plane, fits);
        result.guard = guard.surface;
        result.plane_guard = guard.plane;
        if (window) {
            result.variation.resize(kept);
            result.plane_variation.resize(kept);
            for (std::size_t s = 0; s < n; ++s)
                if (!removed[s]) {
                    result.variation[out_row[s]] = fits[s].variation;
                    result.plane_variation[out_row[s]] = fits[s].plane_variation;
                }
        }
        result.projected =
            detail::applyGuard(guard, fits, points.data, result.kept_xyz.data(), order.data(), out_row.data());
        if (plane.thin_parts) {
            // The second look (ontoNearerSheet) at the kept points whose surface fails the guard; in a window, whose
            // guard is the whole cloud's, at every own point with a plane, into sheet_xyz, for the caller to choose
            // from (exact where its nearest kept neighbour's plane is, which the window fits only for its own points).
            if (window) {  // the kept points' own positions, where they stay
                result.sheet_xyz.resize(3 * kept);
                for (std::size_t s = 0; s < n; ++s)
                    if (!removed[s]) std::copy(ordered.point(s), ordered.point(s) + 3, &result.sheet_xyz[3 * out_row[s]]);
            }
            double* const target = window ? result.sheet_xyz.data() : result.kept_xyz.data();
            std::vector<std::uint8_t> nearest_exact(window ? n : 0, 1);  // by position
            std::size_t moved = 0;
            detail::Progress again(progress, n, 95, 100);
#pragma omp parallel num_threads(detail::threadCount(plane.num_threads)) reduction(+ : moved)
            {
                std::vector<std::uint32_t> chosen(k);
                Buffers buffers;
                std::vector<std::pair<double, std::uint32_t>> heights;
#pragma omp for schedule(dynamic, 256)
                for (long long s = 0; s < count; ++s) {
                    if (!again.advance() || removed[s] || (window && !fitted[s])) continue;
                    if (window ? std::isnan(fits[s].variation) : !detail::failsGuard(guard, fits[s])) continue;
                    keptNeighbours(s, chosen.data(), buffers, k);
                    if (window) {
                        nearest_exact[s] = fitted[chosen[0]] && plane_exact[chosen[0]];
                        if (!fitted[chosen[0]]) continue;
                    }
                    const detail::PlaneFit& nearest = fits[chosen[0]];
                    if (std::isnan(nearest.variation)) continue;
                    moved += detail::ontoNearerSheet(ordered, s, chosen.data(), k, nearest.normal,
                                                     plane.min_deviation_sigmas, heights, &target[3 * out_row[s]]);
                }
            }
            again.throwIfCancelled();
            if (!window) result.projected += moved;
            if (window) {
                for (std::size_t s = 0; s < n; ++s)  // the point's own plane as its neighbours' surfaces leave it
                    nearest_exact[s] = plane_exact[s] && surfaces_exact[s] && nearest_exact[s];
                result.sheet_exact = detail::toCallerOrder(nearest_exact, index);
            }
        }
    }
    if (window) {
        result.exact = detail::toCallerOrder(exact_stage1, index);
        for (std::size_t s = 0; s < surfaces_exact.size(); ++s) plane_exact[s] = plane_exact[s] && surfaces_exact[s];
        result.plane_exact = detail::toCallerOrder(plane_exact, index);
    }
    result.density = detail::toCallerOrder(stage1.density, index);
    return result;
}

}  // namespace pco
