// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
#include <vector>

#include "pco/density_outliers.h"
#include "pco/types.h"

namespace pco {

/// The whole method's result.
struct TwoStageResult {
    DensityResult density;               ///< stage 1, for every input point
    double threshold = 1.0;              ///< the δ applied (the automatic one when asked for)
    std::vector<std::uint8_t> outliers;  ///< 1 for the points stage 1 removes
    std::vector<OutlierReason> reasons;  ///< why, for every input point
    /// The kept points in input order (n_kept × 3), projected by stage 2 when it ran.
    std::vector<double> kept_xyz;
    std::size_t projected = 0;  ///< kept points stage 2 projected (the others sit at edges or corners)
    double guard = 0.0;         ///< the surface-variation bound stage 2 applied (PlaneParams)
    double plane_guard = 0.0;   ///< its bound on the planes under quadrics (PlaneParams::plane_guard_factor)
    /// For a window of a larger cloud (PointsView::margin), whose guard is the whole cloud's and so is
    /// left to the caller (the kept points are moved whatever their plane's variation, both guards infinite):
    /// by input index, exactReasons of stage 1, and 1 where the point's plane is the whole cloud's (every
    /// point nearer than its k-th kept neighbour scored and exact; with neighbour_surfaces, the planes of the kept
    /// neighbours it was checked against too; 0 where stage 2 fitted none); and by row
    /// of kept_xyz, its plane's surface variation (NaN where stage 2 did not fit one) and, under a quadric, the
    /// plane's own, which the plane guard compares (NaN elsewhere). Empty otherwise.
    std::vector<std::uint8_t> exact, plane_exact;
    std::vector<double> variation, plane_variation;
    /// For a window, with PlaneParams::thin_parts, by row of kept_xyz: where each own point goes when its plane
    /// fails the whole cloud's guard (its second look; its position where it stays), and by input index 1 where
    /// that is the whole cloud's (its plane is, and so is its nearest kept neighbour's, whose normal it reads).
    std::vector<double> sheet_xyz;
    std::vector<std::uint8_t> sheet_exact;
};

/// Stage 1 (localDensity, outlierMask), removal, then stage 2 on the kept points, on one kd-tree:
/// each kept point is projected onto the plane of its plane.k_neighbors nearest *kept* points,
/// exactly as projectToLocalPlanes on the kept cloud would, but found in stage 1's neighbour lists.
/// \param threshold δ in [0, 1]; 0 asks for automaticThreshold.
/// \param project false stops after the removal.
/// Throws std::invalid_argument for bad parameters, including plane.k_neighbors ≥ the number of
/// points stage 1 keeps; empty input gives an empty result. In a window, stage 1 scores the own and the
/// scored points (PointsView::role) and stage 2 fits the own ones only; the scale must be local and
/// the viewpoint unused (see localDensity).
TwoStageResult removeOutliersTwoStage(PointsView points, const DensityParams& density, double threshold,
                                      const PlaneParams& plane, bool project, const ProgressFn& progress = {});

/// Upper estimate of the memory removeOutliersTwoStage (or localDensity, with project false) needs
/// for \p n points, in bytes, outputs included; lets a caller refuse a cloud that cannot fit.
std::size_t estimatedWorkingBytes(std::size_t n, const DensityParams& density, const PlaneParams& plane, bool project);

}  // namespace pco
