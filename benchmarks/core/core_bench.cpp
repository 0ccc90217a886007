// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Times the core against the floor: one bare nanoflann kNN pass over all points (OpenMP), on the
// points as given (floor) or through pco::KnnIndex, which orders them along a Morton curve first
// (floor_sorted).
// projection times stage 2 alone (pco::projectToLocalPlanes at its defaults, k neighbours).
//   pco_core_bench POINTS.f64 K THREADS floor|floor_sorted|core|projection [neighborhood|global|point]
//                  [min_component_size]
//   -> one JSON line
// POINTS.f64 is n×3 raw little-endian doubles.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <vector>

#include <nanoflann.hpp>
#include <string>

#include "pco/knn_index.h"
#include "pco/plane_projection.h"
#include "pco/two_stage.h"

namespace {

struct Cloud {
    std::vector<double> xyz;
    std::size_t kdtree_get_point_count() const { return xyz.size() / 3; }
    double kdtree_get_pt(std::size_t i, std::size_t d) const { return xyz[3 * i + d]; }
    template <class B>
    bool kdtree_get_bbox(B&) const { return false; }
};

double secondsSince(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

long statusKb(const char* field) {
    std::ifstream status("/proc/self/status");
    std::string line;
    const std::string prefix = std::string(field) + ":";
    while (std::getline(status, line))
        if (line.compare(0, prefix.size(), prefix) == 0) return std::atol(line.c_str() + prefix.size());
    return -1;
}

/// Resets the peak RSS (VmHWM) to the current RSS, which it returns: the run's own peak follows.
long resetPeakKb() {
    std::ofstream("/proc/self/clear_refs") << "5";
    return statusKb("VmRSS");
}

long peakRssKb() { return statusKb("VmHWM"); }

}  // namespace

int main(int argc, char** argv) {
    if (argc < 5) {
        std::fprintf(stderr, "usage: %s POINTS.f64 K THREADS floor|floor_sorted|core|projection [SCALE] "
                             "[MIN_COMPONENT_SIZE]\n", argv[0]);
        return 2;
    }
    Cloud cloud;
    std::ifstream in(argv[1], std::ios::binary | std::ios::ate);
    cloud.xyz.resize(static_cast<std::size_t>(in.tellg()) / sizeof(double));
    in.seekg(0);
    in.read(reinterpret_cast<char*>(cloud.xyz.data()), cloud.xyz.size() * sizeof(double));
    const int k = std::atoi(argv[2]);
    const int threads = std::atoi(argv[3]);
    const std::string what = argv[4];
    const long n = static_cast<long>(cloud.kdtree_get_point_count());
    const long rss_before = resetPeakKb();

    if (what == "floor") {
        const auto start = std::chrono::steady_clock::now();
        using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3,
                                                         std::uint32_t>;
        Tree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(20));
        double checksum = 0;
#pragma omp parallel num_threads(threads) reduction(+ : checksum)
        {
            std::vector<std::uint32_t> idx(k + 1);
            std::vector<double> dist(k + 1);
#pragma omp for schedule(dynamic, 256)
            for (long i = 0; i < n; ++i) {
                tree.knnSearch(&cloud.xyz[3 * i], k + 1, idx.data(), dist.data());
                checksum += dist[k];
            }
        }
        std::printf("{\"what\": \"floor\", \"n\": %ld, \"seconds\": %.4f, \"checksum\": %.6g, \"peak_rss_kb\": %ld, "
                    "\"rss_before_kb\": %ld}\n", n, secondsSince(start), checksum, peakRssKb(), rss_before);
        return 0;
    }
    const pco::PointsView view{cloud.xyz.data(), static_cast<std::size_t>(n)};
    if (what == "floor_sorted") {
        const auto start = std::chrono::steady_clock::now();
        const pco::KnnIndex index(view);
        const std::vector<std::uint32_t>& order = index.spatialOrder();
        double checksum = 0;
#pragma omp parallel num_threads(threads) reduction(+ : checksum)
        {
            std::vector<std::uint32_t> idx(k), scratch(k + 1);
            std::vector<double> dist(k), scratch_dist(k + 1);
#pragma omp for schedule(dynamic, 256)
            for (long t = 0; t < n; ++t) {
                index.neighborsOf(order[t], k, idx.data(), dist.data(), scratch.data(), scratch_dist.data());
                checksum += dist[k - 1];
            }
        }
        std::printf("{\"what\": \"floor_sorted\", \"n\": %ld, \"seconds\": %.4f, \"checksum\": %.6g, "
                    "\"peak_rss_kb\": %ld, \"rss_before_kb\": %ld}\n",
                    n, secondsSince(start), checksum, peakRssKb(), rss_before);
        return 0;
    }
    if (what == "projection") {
        pco::PlaneParams plane;
        plane.k_neighbors = k;
        plane.num_threads = threads;
        const auto start = std::chrono::steady_clock::now();
        const pco::Projection result = pco::projectToLocalPlanes(view, plane);
        std::printf("{\"what\": \"projection\", \"n\": %ld, \"seconds\": %.4f, \"moved\": %zu, "
                    "\"peak_rss_kb\": %ld, \"rss_before_kb\": %ld}\n",
                    n, secondsSince(start), result.moved, peakRssKb(), rss_before);
        return 0;
    }
    pco::DensityParams density;
    density.k_neighbors = k;
    density.num_threads = threads;
    if (argc > 5) {
        const std::string scale = argv[5];
        density.density_scale = scale == "point"    ? pco::DensityScale::Point
                                : scale == "global" ? pco::DensityScale::Global
                                                    : pco::DensityScale::Neighborhood;
    }
    if (argc > 6) density.min_component_size = std::atoi(argv[6]);
    pco::PlaneParams plane;
    plane.num_threads = threads;
    const auto start = std::chrono::steady_clock::now();
    const pco::TwoStageResult result = pco::removeOutliersTwoStage(view, density, 0.0, plane, true);
    const double seconds = secondsSince(start);
    std::printf("{\"what\": \"core\", \"n\": %ld, \"seconds\": %.4f, \"kept\": %zu, \"peak_rss_kb\": %ld, "
                "\"rss_before_kb\": %ld}\n",
                n, seconds, result.kept_xyz.size() / 3, peakRssKb(), rss_before);
    return 0;
}
