// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/density_outliers.h"

#include <algorithm>
#include <cmath>

#include "detail.h"
#include "pco/knn_index.h"

namespace pco {

namespace {

/// Thread-local kNN buffers, allocated once per thread rather than per point.
struct NeighborBuffers {
    explicit NeighborBuffers(int k)
        : indices(k), dist_sq(k), scratch_indices(k + 1), scratch_dist_sq(k + 1), dist(k) {}

    /// Fills indices/dist with the k neighbours of point i; returns how many were found.
    int find(const KnnIndex& index, std::size_t i, int k) {
        const int found = index.neighborsOf(i, k, indices.data(), dist_sq.data(),
                                            scratch_indices.data(), scratch_dist_sq.data());
        for (int j = 0; j < found; ++j) dist[j] = std::sqrt(dist_sq[j]);
        return found;
    }

    std::vector<std::uint32_t> indices;
    std::vector<double> dist_sq;
    std::vector<std::uint32_t> scratch_indices;
    std::vector<double> scratch_dist_sq;
    std::vector<double> dist;
};

double meanOf(const double* values, int count) {
    double sum = 0.0;
    for (int j = 0; j < count; ++j) sum += values[j];
    return sum / count;
}

/// 1 − LD (Eq 2–3). A zero scale means every non-zero distance is infinitely far.
double probabilityFromDistances(const double* dist, int count, double scale) {
    double density = 0.0;
    for (int j = 0; j < count; ++j) {
        if (scale > 0.0)
            density += std::exp(-dist[j] / scale);
        else if (dist[j] == 0.0)
            density += 1.0;
    }
    return 1.0 - density / count;
}

}  // namespace

std::vector<double> outlierProbability(PointsView points, const DensityParams& params,
                                       const ProgressFn& progress) {
    const std::size_t n = points.size;
    if (n == 0) return {};
    detail::requireK("outlierProbability", params.k_neighbors, 1, n);
    const int k = params.k_neighbors;
    const int threads = detail::threadCount(params.num_threads);
    const long long count = static_cast<long long>(n);  // OpenMP 2 (MSVC) wants a signed index

    KnnIndex index(points);
    std::vector<double> probability(n);
    std::vector<double> mean_dist(n);  // d̄_i of Eq 1
    const bool literal = params.density_scale == DensityScale::Point;
    const int passes = literal ? 1 : 2;

    detail::Progress pass1(progress, n, 0, 100 / passes);
#pragma omp parallel num_threads(threads)
    {
        NeighborBuffers buffers(k);
#pragma omp for schedule(dynamic, 256)
        for (long long i = 0; i < count; ++i) {
            if (!pass1.advance()) continue;
            const int found = buffers.find(index, i, k);
            mean_dist[i] = meanOf(buffers.dist.data(), found);
            if (literal) probability[i] = probabilityFromDistances(buffers.dist.data(), found, mean_dist[i]);
        }
    }
    pass1.throwIfCancelled();
    if (literal) return probability;

    // Serial, so that the global scale does not depend on the thread count.
    double sum = 0.0;
    for (double d : mean_dist) sum += d;
    const double mean_over_cloud = sum / static_cast<double>(n);
    const bool neighborhood = params.density_scale == DensityScale::Neighborhood;

    detail::Progress pass2(progress, n, 100 / passes, 100);
#pragma omp parallel num_threads(threads)
    {
        NeighborBuffers buffers(k);
#pragma omp for schedule(dynamic, 256)
        for (long long i = 0; i < count; ++i) {
            if (!pass2.advance()) continue;
            const int found = buffers.find(index, i, k);
            double scale = mean_over_cloud;
            if (neighborhood) {
                double s = 0.0;
                for (int j = 0; j < found; ++j) s += mean_dist[buffers.indices[j]];
                scale = s / found;
            }
            probability[i] = probabilityFromDistances(buffers.dist.data(), found, scale);
        }
    }
    pass2.throwIfCancelled();
    return probability;
}

double automaticThreshold(const std::vector<double>& probabilities) {
    if (probabilities.empty()) return 1.0;
    auto median = [](std::vector<double> v) {
        const std::size_t mid = v.size() / 2;
        std::nth_element(v.begin(), v.begin() + mid, v.end());
        if (v.size() % 2) return v[mid];
        const double upper = v[mid];
        return 0.5 * (upper + *std::max_element(v.begin(), v.begin() + mid));
    };
    const double center = median(probabilities);
    std::vector<double> deviation(probabilities.size());
    for (std::size_t i = 0; i < probabilities.size(); ++i) deviation[i] = std::abs(probabilities[i] - center);
    return std::min(1.0, center + 3.0 * 1.4826 * median(std::move(deviation)));
}

std::vector<std::uint8_t> thresholdMask(const std::vector<double>& probabilities, double threshold) {
    std::vector<std::uint8_t> mask(probabilities.size());
    for (std::size_t i = 0; i < probabilities.size(); ++i) mask[i] = probabilities[i] >= threshold ? 1 : 0;
    return mask;
}

}  // namespace pco
