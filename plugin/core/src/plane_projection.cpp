// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/plane_projection.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "detail.h"
#include "pco/knn_index.h"
#include "plane_fit.h"

namespace pco {

namespace {

/// One thread's buffers for a point's k nearest neighbours, by position. A thread's successive positions are
/// mostly neighbours: the last full search bounds the next (kNearestBoundSq), which leaves its result unchanged.
struct Search {
    Search(const KnnIndex& index, int k) : index(index), positions(k), dist_sq(k), scratch_positions(k + 1),
                                           scratch_dist_sq(k + 1) {}
    int of(std::size_t s) {
        const int k = static_cast<int>(positions.size());
        const PointsView points = index.orderedPoints();
        const double bound_sq = last >= 0 ? kNearestBoundSq(points.point(s), points.point(last), last_kth_dist_sq)
                                          : std::numeric_limits<double>::infinity();
        const int found = index.neighborsOfPosition(s, k, positions.data(), dist_sq.data(), scratch_positions.data(),
                                                    scratch_dist_sq.data(), bound_sq);
        if (found == k) {
            last = static_cast<long long>(s);
            last_kth_dist_sq = dist_sq[k - 1];
        }
        return found;
    }
    const KnnIndex& index;
    std::vector<std::uint32_t> positions;
    std::vector<double> dist_sq;
    std::vector<std::uint32_t> scratch_positions;
    std::vector<double> scratch_dist_sq;
    long long last = -1;
    double last_kth_dist_sq = 0.0;
};

}  // namespace

Projection projectToLocalPlanes(PointsView points, const PlaneParams& params, const ProgressFn& progress) {
    const std::size_t n = points.size;
    Projection result;
    if (n == 0) return result;
    detail::requireK("projectToLocalPlanes", params.k_neighbors, 3, n);
    detail::requirePlaneGuards("projectToLocalPlanes", params);
    const int k = detail::planeNeighbours(params, n);
    const long long count = static_cast<long long>(n);
    const bool window = points.margin != nullptr;
    const auto own = [&](std::size_t row) { return !points.role || points.role[row] == kOwnPoint; };

    detail::report(progress, 0);
    const KnnIndex index(points);
    detail::report(progress, detail::kIndexPercent);
    const PointsView ordered = index.orderedPoints();  // queries in spatial order: cache-friendly
    const std::vector<std::uint32_t>& order = index.spatialOrder();
    std::vector<double>& projected = result.xyz;
    projected.assign(points.data, points.data + 3 * n);
    std::vector<detail::PlaneFit> fits(n);  // by position: a point's neighbours' fits lie nearby in memory
    // In a window, by input index: 1 where the point's plane is the whole cloud's (its neighbours lie within its
    // margin), and its nearest neighbour's, which its second look reads, too.
    std::vector<std::uint8_t> fit_exact(window ? n : 0);
    // With neighbour_surfaces, by position: the first `reads` of each point's sorted neighbours, whose surfaces it is
    // checked against (k ≥ reads are found for every point: k < n).
    const int reads = std::min(params.k_neighbors, k);
    std::vector<std::uint32_t> nearest_positions(params.neighbour_surfaces ? n * reads : 0);
    // Fits position s's plane, writing its move (if any) to out.
    const auto fit = [&](Search& search, std::size_t s, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver,
                         double* out) {
        const int found = search.of(s);
        const std::size_t row = order[s];
        fits[s] = detail::fitAndProject(ordered, s, search.positions.data(), found, params, solver, out);
        if (window) fit_exact[row] = std::sqrt(search.dist_sq[found - 1]) < points.margin[row];
        if (!nearest_positions.empty())
            std::copy(search.positions.begin(), search.positions.begin() + reads, &nearest_positions[s * reads]);
    };
    detail::Progress pass(progress, n, detail::kIndexPercent, params.thin_parts ? 90 : 100);
#pragma omp parallel num_threads(detail::threadCount(params.num_threads))
    {
        Search search(index, k);
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
#pragma omp for schedule(dynamic, 256)
        for (long long s = 0; s < count; ++s)
            if (pass.advance() && own(order[s])) fit(search, s, solver, &projected[3 * order[s]]);
    }
    pass.throwIfCancelled();
    // In a window, the planes of the neighbours (not the window's own points) that a look below reads: the first
    // \p first (sorted, at most reads) of each own point that \p wants, by position; from nearest_positions where
    // they are stored.
    std::vector<std::uint8_t> has_fit(window ? n : 0, 0);
    for (std::size_t s = 0; s < has_fit.size(); ++s) has_fit[s] = own(order[s]);
    const auto fitNeighbours = [&](const auto& wants, int first) {
        std::vector<std::uint8_t> needed(n, 0);
        const bool stored = !nearest_positions.empty();
#pragma omp parallel num_threads(detail::threadCount(params.num_threads))
        {
            Search search(index, stored ? 1 : first);  // searches only where the fit pass stored no neighbours
            std::vector<std::uint32_t> mine;
#pragma omp for schedule(dynamic, 256) nowait
            for (long long s = 0; s < count; ++s) {
                if (!wants(s)) continue;
                const int found = stored ? first : std::min(search.of(s), first);
                const std::uint32_t* around = stored ? &nearest_positions[s * reads] : search.positions.data();
                for (int j = 0; j < found; ++j)
                    if (!has_fit[around[j]]) mine.push_back(around[j]);
            }
#pragma omp critical
            for (const std::uint32_t position : mine) needed[position] = 1;
        }
#pragma omp parallel num_threads(detail::threadCount(params.num_threads))
        {
            Search search(index, k);
            Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
            double unused[3];  // a neighbour's own move is not the window's to make
#pragma omp for schedule(dynamic, 256)
            for (long long s = 0; s < count; ++s)
                if (needed[s]) {
                    fit(search, s, solver, unused);
                    fits[s].off_plane = false;
                }
        }
        for (std::size_t s = 0; s < n; ++s) has_fit[s] = has_fit[s] || needed[s];
    };
    // In a window, by input index: 1 where the neighbours' surfaces a point was checked against are the whole cloud's.
    std::vector<std::uint8_t> surfaces_exact(window ? n : 0, 1);
    if (params.neighbour_surfaces) {
        // The points their own fit leaves in place, against their neighbours' surfaces (ontoNeighbourSurfaces).
        const auto stays = [&](std::size_t s) {
            const detail::PlaneFit& fit = fits[s];
            return own(order[s]) && !std::isnan(fit.variation) && !fit.off_plane;
        };
        if (window) fitNeighbours(stays, reads);
        std::vector<std::uint8_t> onto(n, 0);  // by position
        const auto fitOf = [&](std::uint32_t position) { return &fits[position]; };
#pragma omp parallel for schedule(dynamic, 256) num_threads(detail::threadCount(params.num_threads))
        for (long long s = 0; s < count; ++s) {
            if (!stays(s)) continue;
            const std::size_t row = order[s];
            const std::uint32_t* around = &nearest_positions[s * reads];
            for (int j = 0; window && j < reads; ++j) surfaces_exact[row] &= fit_exact[order[around[j]]];
            onto[s] = detail::ontoNeighbourSurfaces(ordered, s, fits[s], around, reads, fitOf, &projected[3 * row]);
        }
        for (std::size_t s = 0; s < n; ++s) fits[s].off_plane = fits[s].off_plane || onto[s];
    }
    if (params.thin_parts) {
        // The points a fit moves, against the faces of a thin part around them (ontoThinPartFace).
#pragma omp parallel num_threads(detail::threadCount(params.num_threads))
        {
            Search search(index, k);
            detail::FacesScratch scratch;
#pragma omp for schedule(dynamic, 256)
            for (long long s = 0; s < count; ++s) {
                const std::size_t row = order[s];
                if (!own(row) || !fits[s].off_plane) continue;
                const int found = search.of(s);
                const detail::FacesLook look = detail::ontoThinPartFace(
                    ordered, s, search.positions.data(), found, fits[s].neighbours, params.min_deviation_sigmas,
                    scratch, &projected[3 * row]);
                if (look == detail::FacesLook::Stays) fits[s].off_plane = false;
            }
        }
    }
    const detail::Guard guard = detail::guardFor(params, fits);
    result.guard = guard.surface;
    result.plane_guard = guard.plane;
    result.moved = detail::applyGuard(guard, fits, points.data, projected.data(), order.data(), order.data());
    if (params.thin_parts) {
        // The second look (ontoNearerSheet) at the points whose surface fails the guard; in a window, whose guard is
        // the whole cloud's, at every own point with a plane, into sheet_xyz, for the caller to choose from.
        const auto looksAgain = [&](std::size_t s) {
            const double variation = fits[s].variation;
            return own(order[s]) && (window ? !std::isnan(variation) : detail::failsGuard(guard, fits[s]));
        };
        if (window) {  // the nearest neighbours' planes, where they are not the window's own points
            fitNeighbours(looksAgain, 1);
            result.sheet_xyz.assign(points.data, points.data + 3 * n);
        }
        double* const target = window ? result.sheet_xyz.data() : projected.data();
        std::size_t moved = 0;
        std::vector<std::uint8_t> nearest_exact(window ? n : 0, 1);  // by input index
        detail::Progress again(progress, n, 90, 100);
#pragma omp parallel num_threads(detail::threadCount(params.num_threads)) reduction(+ : moved)
        {
            Search search(index, k);
            std::vector<std::pair<double, std::uint32_t>> heights;
#pragma omp for schedule(dynamic, 256)
            for (long long s = 0; s < count; ++s) {
                if (!again.advance() || !looksAgain(s)) continue;
                const int found = search.of(s);
                const std::size_t row = order[s], nearest = search.positions[0];
                if (window) nearest_exact[row] = fit_exact[order[nearest]];
                if (std::isnan(fits[nearest].variation)) continue;
                moved += detail::ontoNearerSheet(ordered, s, search.positions.data(), found, fits[nearest].normal,
                                                 params.min_deviation_sigmas, heights, &target[3 * row]);
            }
        }
        again.throwIfCancelled();
        if (!window) result.moved += moved;
        for (std::size_t row = 0; row < nearest_exact.size(); ++row) fit_exact[row] = fit_exact[row] && nearest_exact[row];
    }
    if (window) {
        result.exact.resize(n);
        for (std::size_t row = 0; row < n; ++row) result.exact[row] = own(row) && fit_exact[row] && surfaces_exact[row];
        result.variation.assign(n, std::nan(""));
        result.plane_variation.assign(n, std::nan(""));
        for (std::size_t s = 0; s < n; ++s)
            if (own(order[s])) {
                result.variation[order[s]] = fits[s].variation;
                result.plane_variation[order[s]] = fits[s].plane_variation;
            }
    }
    return result;
}

std::size_t estimatedProjectionBytes(std::size_t n) {
    // Index: coordinates, Morton order both ways, nanoflann's permutation and nodes. Output: n × 3,
    // each point's plane fit (detail::PlaneFit), a copy of its surface variation for the guard's median and, in a
    // window, where its second look sends it.
    const std::size_t per_point = 24 + 3 * 4 + 8 + 24 + sizeof(detail::PlaneFit) + 8 + 24;
    return n * per_point + (1u << 20);
}

}  // namespace pco
