// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "plane_fit.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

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
    if (params.plane_scales < 1)
        throw std::invalid_argument(std::string(function) + ": plane_scales must be >= 1, got " +
                                    std::to_string(params.plane_scales));
}

double guardFor(const PlaneParams& params, const std::vector<PlaneFit>& fits) {
    if (params.noise_guard_factor == 0.0) return params.max_surface_variation;
    std::vector<double> defined;
    defined.reserve(fits.size());
    for (const PlaneFit& fit : fits)
        if (!std::isnan(fit.variation)) defined.push_back(fit.variation);
    if (defined.empty()) return params.max_surface_variation;
    const std::size_t mid = defined.size() / 2;
    std::nth_element(defined.begin(), defined.begin() + mid, defined.end());
    return std::max(params.max_surface_variation, params.noise_guard_factor * defined[mid]);
}

std::size_t applyGuard(double guard, const std::vector<PlaneFit>& fits, const double* original, double* moved,
                       const std::uint32_t* source) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < fits.size(); ++i) {
        if (fits[i].variation <= guard) {  // false for NaN
            kept += fits[i].off_plane;
            continue;
        }
        const double* from = original + 3 * static_cast<std::size_t>(source ? source[i] : i);
        std::copy(from, from + 3, moved + 3 * i);
    }
    return kept;
}

}  // namespace detail
}  // namespace pco
