// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <vector>

#include "pco/types.h"

namespace pco {

/// Stage 2: moves every point onto the least-squares plane of its k nearest neighbours (the point
/// itself excluded): centroid p̄ and normal n (eigenvector of the smallest eigenvalue of the
/// covariance, Eq 5), dis = (p − p̄)·n (Eq 6), p' = p − dis·n (Eq 7). All planes are fitted to the
/// input positions, so the result does not depend on the order or the thread count. A point keeps
/// its position when its neighbourhood spans no plane (all neighbours coincident or collinear) or
/// is not flat (surface variation above params.max_surface_variation).
/// \param points the cloud; all coordinates finite, else std::invalid_argument.
/// \param params k in [3, n − 1] and max_surface_variation in (0, 1], else std::invalid_argument.
/// \return n×3 row-major projected coordinates; empty for an empty cloud.
std::vector<double> projectToLocalPlanes(PointsView points, const PlaneParams& params,
                                         const ProgressFn& progress = {});

/// Upper estimate of the memory projectToLocalPlanes needs for \p n points, in bytes, its output
/// included.
std::size_t estimatedProjectionBytes(std::size_t n);

}  // namespace pco
