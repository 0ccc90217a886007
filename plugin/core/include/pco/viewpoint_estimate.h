// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <array>
#include <limits>

#include "pco/types.h"

namespace pco {

/// Where the scanner of a single-station scan stood, as its sampling tells (see kViewpointSamplePoints).
struct ViewpointEstimate {
    bool found = false;                ///< one station explains the sampling: spread and range ratio pass
    std::array<double, 3> position{};  ///< the fitted station (also when not found, if the fit converged)
    /// Median absolute deviation of log(nearest gap / range) from the fitted station; infinite when no
    /// station could be fitted (no growth of the gaps with position, a fit that diverged).
    double spread = std::numeric_limits<double>::infinity();
    double range_ratio = 0.0;  ///< 90th over 10th percentile of the sample's ranges from the station
};

/// Fits the station to \p points.size points and \p nearest_gap, each point's distance to its nearest
/// other point (0 for duplicates, which are left out): log gap = log Δ + log ‖p − c‖ by Gauss–Newton with
/// Huber weights (scale kViewpointMaxSpread), from a linear start (‖p − c‖² = α gap², reweighted), from the
/// points' centre and from a diagonal away from it along each axis; the smallest spread wins. The starts run
/// on \p num_threads threads (0: OpenMP's default); the result does not depend on their number. Fewer than
/// 10 usable points: not found.
ViewpointEstimate estimateViewpoint(PointsView points, const double* nearest_gap, int num_threads = 0);

}  // namespace pco
