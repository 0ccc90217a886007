// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/density_outliers.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "detail.h"
#include "pco/knn_index.h"

namespace pco {

namespace {

// 4 robust sigmas: measured best on the labelled benchmark (benchmarks/RESULTS.md).
constexpr double kAutomaticThresholdSigmas = 4.0;
// On noisy scans the surface's 99th percentile of pro lies 0.05 above its median
// (benchmarks/reading_the_paper.md); regular meshes have almost no spread and need the floor.
constexpr double kMinThresholdGap = 0.05;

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

/// Union-find with path halving; serial, so its result cannot depend on the thread count.
class DisjointSets {
public:
    explicit DisjointSets(std::size_t n) : parent_(n) {
        for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
    }
    std::uint32_t find(std::uint32_t i) {
        while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
        return i;
    }
    void unite(std::uint32_t a, std::uint32_t b) {
        a = find(a);
        b = find(b);
        if (a != b) parent_[std::max(a, b)] = std::min(a, b);
    }

private:
    std::vector<std::uint32_t> parent_;
};

double distance(PointsView points, std::size_t a, std::size_t b) {
    const double* p = points.point(a);
    const double* q = points.point(b);
    return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
}

double medianOf(std::vector<double>& values) {
    const std::size_t mid = values.size() / 2;
    std::nth_element(values.begin(), values.begin() + mid, values.end());
    if (values.size() % 2) return values[mid];
    return 0.5 * (values[mid] + *std::max_element(values.begin(), values.begin() + mid));
}

/// Marks the points of the components that are detached from the largest one (see DensityResult).
/// \p graph holds each point's first m neighbours, \p spacing its distance to the m-th.
std::vector<std::uint8_t> detachedComponents(PointsView points, const std::vector<std::uint32_t>& graph, int m,
                                             const std::vector<double>& spacing, int min_component_size) {
    const std::size_t n = points.size;
    DisjointSets sets(n);
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t* mine = &graph[i * m];
        for (int j = 0; j < m; ++j) {
            const std::uint32_t other = mine[j];
            const double d = distance(points, i, other);
            const std::uint32_t* theirs = &graph[static_cast<std::size_t>(other) * m];
            const bool mutual = std::find(theirs, theirs + m, static_cast<std::uint32_t>(i)) != theirs + m;
            if (d == 0.0 || (mutual && d <= kGraphLinkFactor * std::min(spacing[i], spacing[other])))
                sets.unite(static_cast<std::uint32_t>(i), other);
        }
    }
    // Group the points by component (roots are component minima, so this order is deterministic).
    std::vector<std::uint32_t> root(n), order(n);
    for (std::size_t i = 0; i < n; ++i) {
        root[i] = sets.find(static_cast<std::uint32_t>(i));
        order[i] = static_cast<std::uint32_t>(i);
    }
    std::stable_sort(order.begin(), order.end(), [&root](std::uint32_t a, std::uint32_t b) { return root[a] < root[b]; });
    struct Component {
        std::size_t begin, end;
        double median_spacing;
    };
    std::vector<Component> components;
    std::vector<double> values;
    for (std::size_t begin = 0; begin < n;) {
        std::size_t end = begin;
        values.clear();
        while (end < n && root[order[end]] == root[order[begin]]) values.push_back(spacing[order[end++]]);
        components.push_back({begin, end, medianOf(values)});
        begin = end;
    }
    const auto largest = std::max_element(components.begin(), components.end(), [](const Component& a, const Component& b) {
        return a.end - a.begin < b.end - b.begin;
    });
    std::vector<std::uint8_t> detached(n, 0);
    for (auto c = components.begin(); c != components.end(); ++c) {
        const bool small = c->end - c->begin < static_cast<std::size_t>(min_component_size);
        const bool sparse = c->median_spacing > kSparseComponentFactor * largest->median_spacing;
        if (c != largest && (small || sparse))
            for (std::size_t p = c->begin; p < c->end; ++p) detached[order[p]] = 1;
    }
    return detached;
}

}  // namespace

DensityResult localDensity(PointsView points, const DensityParams& params, const ProgressFn& progress) {
    const std::size_t n = points.size;
    DensityResult result;
    if (n == 0) return result;
    detail::requireK("localDensity", params.k_neighbors, 1, n);
    if (params.min_component_size < 0)
        throw std::invalid_argument("localDensity: min_component_size must be >= 0, got " +
                                    std::to_string(params.min_component_size));
    const int k = params.k_neighbors;
    const int m = std::min(k, kGraphNeighbors);
    const int threads = detail::threadCount(params.num_threads);
    const long long count = static_cast<long long>(n);  // OpenMP 2 (MSVC) wants a signed index

    KnnIndex index(points);
    std::vector<double>& probability = result.probability;
    probability.resize(n);
    std::vector<double> mean_dist(n);          // d̄_i of Eq 1
    std::vector<double> spacing(n);            // distance to the m-th neighbour (d̄_i if that is 0)
    std::vector<std::uint32_t> graph(n * m);   // first m neighbours: the component graph's edges
    const bool literal = params.density_scale == DensityScale::Point;
    const int passes = literal ? 1 : 2;

    detail::Progress pass1(progress, n, 0, 90 / passes);
#pragma omp parallel num_threads(threads)
    {
        NeighborBuffers buffers(k);
#pragma omp for schedule(dynamic, 256)
        for (long long i = 0; i < count; ++i) {
            if (!pass1.advance()) continue;
            const int found = buffers.find(index, i, k);
            mean_dist[i] = meanOf(buffers.dist.data(), found);
            spacing[i] = buffers.dist[m - 1] > 0.0 ? buffers.dist[m - 1] : mean_dist[i];
            std::copy(buffers.indices.begin(), buffers.indices.begin() + m, graph.begin() + i * m);
            if (literal) probability[i] = probabilityFromDistances(buffers.dist.data(), found, mean_dist[i]);
        }
    }
    pass1.throwIfCancelled();

    if (!literal) {
        // Serial, so that the global scale does not depend on the thread count.
        double sum = 0.0;
        for (double d : mean_dist) sum += d;
        const double mean_over_cloud = sum / static_cast<double>(n);
        const bool neighborhood = params.density_scale == DensityScale::Neighborhood;
        detail::Progress pass2(progress, n, 45, 90);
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
    }
    result.detached = params.min_component_size > 0
                          ? detachedComponents(points, graph, m, spacing, params.min_component_size)
                          : std::vector<std::uint8_t>(n, 0);
    if (progress && !progress(100)) throw Cancelled();
    return result;
}

double automaticThreshold(const std::vector<double>& probabilities) {
    if (probabilities.empty()) return 1.0;
    std::vector<double> values(probabilities);
    const double center = medianOf(values);
    std::vector<double> deviation(probabilities.size());
    for (std::size_t i = 0; i < probabilities.size(); ++i) deviation[i] = std::abs(probabilities[i] - center);
    // The floor keeps clouds with little spread (regular meshes, MAD 0) from losing their tail.
    const double spread = std::max(kAutomaticThresholdSigmas * 1.4826 * medianOf(deviation), kMinThresholdGap);
    return std::min(1.0, center + spread);
}

std::vector<std::uint8_t> outlierMask(const DensityResult& result, double threshold) {
    const std::size_t n = result.probability.size();
    std::vector<std::uint8_t> mask(n);
    for (std::size_t i = 0; i < n; ++i)
        mask[i] = result.probability[i] >= threshold || (i < result.detached.size() && result.detached[i]) ? 1 : 0;
    return mask;
}

}  // namespace pco
