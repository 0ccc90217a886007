// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
#include <vector>

#include "pco/types.h"

namespace pco {

/// The projected cloud and the guard that decided it.
struct Projection {
    std::vector<double> xyz;  ///< n×3 row-major; empty for an empty cloud
    double guard = 0.0;       ///< the surface-variation bound applied (PlaneParams)
    /// the plane guard's bound on the planes under quadrics (PlaneParams::plane_guard_factor; infinite without it)
    double plane_guard = 0.0;
    std::size_t moved = 0;    ///< points within it, moved onto their planes
    /// For a window of a larger cloud (PointsView::margin), by input index: the surface variation of each
    /// point's plane (NaN where none is defined), which the guard compares, and 1 where the plane is the
    /// whole cloud's (its neighbours lie within the point's margin), and so are, with neighbour_surfaces, those of
    /// the neighbours it was checked against. Empty for a whole cloud. Only the
    /// window's own points (PointsView::role) are fitted: the others stay, NaN, 0.
    std::vector<double> variation;
    std::vector<double> plane_variation;  ///< by input index: the plane's variation under a quadric, else NaN
    std::vector<std::uint8_t> exact;
    /// For a window, with PlaneParams::thin_parts: n×3 row-major, where each own point whose plane fails the
    /// whole cloud's guard goes (its second look, whatever the window's guard; its position where it stays).
    /// exact covers it too.
    std::vector<double> sheet_xyz;
};

/// Stage 2: moves points onto the least-squares plane of their k nearest neighbours (the point
/// itself excluded): centroid p̄ and normal n (eigenvector of the smallest eigenvalue of the
/// covariance, Eq 5), dis = (p − p̄)·n (Eq 6), p' = p − dis·n (Eq 7). All planes are fitted to the
/// input positions, so the result does not depend on the order or the thread count. A point keeps
/// its position when its neighbourhood spans no plane (all neighbours coincident or collinear) or
/// is not flat: surface variation above max(params.max_surface_variation,
/// params.noise_guard_factor × the cloud's median surface variation), or under a quadric a plane rougher than
/// params.plane_guard_factor × the median of such planes. With params.neighbour_surfaces, a point its
/// own fit leaves in place may move onto a neighbour's surface instead (PlaneParams::neighbour_surfaces).
/// \param points the cloud; all coordinates finite, else std::invalid_argument.
/// \param params k in [3, n − 1], max_surface_variation in (0, 1] and noise_guard_factor ≥ 0, else
/// std::invalid_argument.
Projection projectToLocalPlanes(PointsView points, const PlaneParams& params, const ProgressFn& progress = {});

/// Upper estimate of the memory projectToLocalPlanes needs for \p n points, in bytes, its output
/// included.
std::size_t estimatedProjectionBytes(std::size_t n);

}  // namespace pco
