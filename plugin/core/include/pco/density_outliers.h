// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
#include <vector>

#include "pco/types.h"
#include "pco/viewpoint_estimate.h"

namespace pco {

/// Per-point results of stage 1.
struct DensityResult {
    /// pro(p_i) = 1 − LD(p_i) (Eq 1–3), in [0, 1].
    std::vector<double> probability;
    /// 1 where the point's connected component of the neighbour graph (see kGraphNeighbors) is not the
    /// largest, has fewer than min_component_size points, stands apart (its points' nearest neighbours lie in
    /// it), fills a volume and is not attached to a kept part (kGroupAttachFactor): a part of at least
    /// min_component_size points, or the largest, reached through points whose pro is below the δ; nor, with
    /// kMinAttachedGroup points or more, inside a volume of kept points (kInsideVolumeSigmas). All 0 when
    /// min_component_size is 0.
    std::vector<std::uint8_t> detached;
    /// With a viewpoint: 1 for veil points (see DensityParams::viewpoint), and the angular step
    /// estimated (radians); empty and 0 without.
    std::vector<std::uint8_t> veil;
    double angular_step = 0.0;
    /// 1 where a point that the δ stage 1 applied or the veil test would remove is kept as part of a line
    /// (kLineNeighbors) or lies inside a volume of kept points (kVolumeVariation), or, with a viewpoint, one that
    /// those or its small group would remove lies on the near side of such a volume (kNearSideSteps); 0 elsewhere, and
    /// for points another δ would remove. Under DensityScale::Surroundings only (the others read the paper's
    /// Eq 4 alone): empty under the others.
    std::vector<std::uint8_t> structure;
    /// 1 where a point that its density keeps lies among strays (kStrayCompanyShare); under
    /// DensityScale::Surroundings with min_component_size above 0 only: empty otherwise.
    std::vector<std::uint8_t> among_strays;
    /// Points in the largest component of the neighbour graph; 0 when min_component_size is 0.
    std::size_t largest_component = 0;
    /// For a window of a larger cloud (PointsView::margin): 1 where the point's pro is exactly the whole
    /// cloud's, and 1 where its group test is (and, for a point that may lie among strays, all its k
    /// neighbours have a pro). Exactness is judged where each point read lies: a value is the whole cloud's
    /// when the search that found what it reads lay within the margin of the point searched from (its own
    /// k neighbours, each neighbour's for its statistic, spacing or line test, each group member's), so a
    /// window need only hold the neighbourhoods of the points a decision reads. Empty for a whole cloud; see
    /// exactReasons.
    std::vector<std::uint8_t> pro_exact, group_exact;
    /// In a window: how far each point's own searches looked (its k neighbours, a group member's nearest
    /// outside points), as far as the window let them; infinite for a neighbour-only point nothing read.
    /// Where it is not below the point's margin, what the point's values read may lie beyond the window.
    std::vector<double> reach;
    /// With estimate_viewpoint and no viewpoint given (whole clouds only): what the estimate found; when
    /// found, the veil test above ran from its position.
    ViewpointEstimate viewpoint_estimate;
};

/// Stage 1. LD(p_i) = 1/k Σ_j exp(−‖p_i − q_j‖ / d̄) over the k nearest neighbours q_j of p_i, with
/// d̄ chosen by \p params.density_scale; small groups attach to what the automatic δ keeps (selectOutliers
/// takes the δ). Where d̄ is 0 (stacks of duplicates), coincident neighbours
/// count exp(0) = 1 and all others 0.
/// \param points the cloud; all coordinates finite, else std::invalid_argument.
/// \param params k in [1, n − 1] and min_component_size ≥ 0, else std::invalid_argument.
/// \return empty vectors for an empty cloud. Independent of the thread count.
/// In a window (\p points.margin set) the largest component is not spared the small-group test (the whole
/// cloud's largest may lie outside), so the window's result is the whole cloud's where that one has at
/// least min_component_size points; the scale must be local (not Global) and the viewpoint unused (its
/// angular step is a median over the whole cloud), else std::invalid_argument; nor is it estimated there.
DensityResult localDensity(PointsView points, const DensityParams& params, const ProgressFn& progress = {});

/// The δ used when the user asks for an automatic threshold. Under DensityScale::Surroundings it is
/// 1 − exp(−kSurroundingsRatio), the same for every cloud. Under the other scales it is
/// median(pro) + 4 · 1.4826 · MAD(pro), four robust standard deviations above the typical point (at
/// least 0.05 above the median), at most 1; empty input gives 1.
double automaticThreshold(const std::vector<double>& probabilities, DensityScale scale);

/// Why stage 1 removes a point.
enum class OutlierReason : std::uint8_t {
    Kept = 0,
    Sparse = 1,      ///< pro ≥ δ: far from its neighbours for the sampling around it
    SmallGroup = 2,  ///< in a detached component with fewer than min_component_size points
    Veil = 3,        ///< far from its neighbours for the scanner's angular step at its range
    AmongStrays = 4, ///< dense enough, but most of what lies around it is sparse outliers (kStrayCompanyShare)
};

/// The reason of each point: Kept on a structure, else Sparse, else Veil, else AmongStrays, else SmallGroup.
std::vector<OutlierReason> outlierReasons(const DensityResult& result, double threshold);

/// In a window (DensityResult::pro_exact set): 1 where the point's reason is the whole cloud's: its pro is
/// exact, and so is its group test unless pro alone removes it. Empty for a whole cloud.
std::vector<std::uint8_t> exactReasons(const DensityResult& result, const std::vector<OutlierReason>& reasons);

/// 1 where the reason is not Kept, else 0.
std::vector<std::uint8_t> removedMask(const std::vector<OutlierReason>& reasons);

/// What the filters store as vertex quality: pro, or 1 for the points removed for another reason
/// than their density (small groups, veil points, points among strays), which pro alone would show as trustworthy.
std::vector<double> outlierScore(const DensityResult& result, const std::vector<OutlierReason>& reasons);

/// Stage 1 and its decision, as both filters apply it.
struct Stage1Selection {
    DensityResult density;
    double threshold = 1.0;               ///< the δ applied
    std::vector<OutlierReason> reasons;   ///< per input point
};

/// localDensity with the δ \p requested_threshold in [0, 1], 0 asking for automaticThreshold (else
/// std::invalid_argument), small groups attaching to the points it keeps, then outlierReasons.
Stage1Selection selectOutliers(PointsView points, const DensityParams& params, double requested_threshold,
                               const ProgressFn& progress = {});

/// Throws std::invalid_argument unless \p threshold is in [0, 1] (0 = automatic).
void requireThreshold(const char* function, double threshold);

/// Throws std::invalid_argument unless k is in [1, n − 1], min_component_size ≥ 0 and the viewpoint,
/// if used, finite, for \p n points.
void requireDensityParams(const char* function, const DensityParams& params, std::size_t n);

/// Throws std::invalid_argument unless the density scale is local (not Global) and no viewpoint is used: what
/// a window of a larger cloud (PointsView::margin) can be judged by.
void requireLocalModel(const char* function, const DensityParams& params);

/// removedMask(outlierReasons(result, threshold)): 1 where probability ≥ \p threshold (Eq 4 negated)
/// or the point is detached, else 0.
std::vector<std::uint8_t> outlierMask(const DensityResult& result, double threshold);

}  // namespace pco
