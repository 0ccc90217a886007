// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <cstdint>
#include <vector>

#include "pco/types.h"

namespace pco {

/// Stage 1: the outlier probability pro(p_i) = 1 − LD(p_i) of every point (Eq 1–3), with
/// LD(p_i) = 1/k Σ_j exp(−‖p_i − q_j‖ / d̄) over the k nearest neighbours q_j of p_i and d̄
/// chosen by \p params.density_scale. Points whose d̄ is 0 (stacks of duplicates) count each
/// coincident neighbour as exp(0) = 1 and every other one as 0.
/// \param points the cloud; all coordinates finite, else std::invalid_argument.
/// \param params k in [1, n − 1], else std::invalid_argument.
/// \return n probabilities in [0, 1]; empty for an empty cloud. Independent of the thread count.
std::vector<double> outlierProbability(PointsView points, const DensityParams& params,
                                       const ProgressFn& progress = {});

/// The δ used when the user asks for an automatic threshold: median(pro) + 3 · 1.4826 · MAD(pro),
/// i.e. three robust standard deviations above the typical point. Empty input gives 1.
double automaticThreshold(const std::vector<double>& probabilities);

/// 1 where probability ≥ \p threshold (an outlier, Eq 4 negated), else 0.
std::vector<std::uint8_t> thresholdMask(const std::vector<double>& probabilities, double threshold);

}  // namespace pco
