// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// White-box: stage 1 walks the cloud in blocks of positions; the answer must not depend on them.
#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "stage1.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::view;

namespace {

/// Whether point i lies on the flat plane of its \p count nearest neighbours whose spacing is at most
/// \p scale (the densest), within 3 of their deviations from it plus a tenth of \p scale.
bool onPlaneOfDensest(const std::vector<double>& xyz, std::size_t i,
                      const std::vector<std::pair<double, std::size_t>>& knn, const std::vector<double>& spacing,
                      double scale, int count) {
    std::vector<Eigen::Vector3d> dense;
    for (const auto& q : knn)
        if (spacing[q.second] <= scale && static_cast<int>(dense.size()) < count)
            dense.emplace_back(xyz[3 * q.second], xyz[3 * q.second + 1], xyz[3 * q.second + 2]);
    if (dense.size() < 3) return false;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const auto& d : dense) centroid += d / dense.size();
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (const auto& d : dense) covariance += (d - centroid) * (d - centroid).transpose() / dense.size();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    const Eigen::Vector3d values = solver.eigenvalues();
    if (values(0) > kDenseSurfaceFlatness * values.sum()) return false;
    const Eigen::Vector3d p(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    return std::abs((p - centroid).dot(solver.eigenvectors().col(0))) <=
           kDenseSurfaceSigmas * std::sqrt(std::max(values(0), 0.0)) + kDenseSurfaceSlack * scale;
}

/// Eq 1–3 evaluated directly from all pairwise distances, for each scale.
std::vector<double> directProbability(const std::vector<double>& xyz, int k, DensityScale scale) {
    const std::size_t n = xyz.size() / 3;
    std::vector<std::vector<std::pair<double, std::size_t>>> knn(n);
    std::vector<double> mean_dist(n), spacing(n);
    for (std::size_t i = 0; i < n; ++i) {
        std::vector<std::pair<double, std::size_t>> all;
        for (std::size_t j = 0; j < n; ++j) {
            if (j == i) continue;
            double s = 0;
            for (int c = 0; c < 3; ++c) s += (xyz[3 * i + c] - xyz[3 * j + c]) * (xyz[3 * i + c] - xyz[3 * j + c]);
            all.push_back({std::sqrt(s), j});
        }
        std::partial_sort(all.begin(), all.begin() + k, all.end());
        knn[i].assign(all.begin(), all.begin() + k);
        double sum = 0;
        for (const auto& q : knn[i]) sum += q.first;
        mean_dist[i] = sum / k;
        const int nearest = std::min(k, kSpacingNeighbors);
        spacing[i] = 0;
        for (int j = 0; j < nearest; ++j) spacing[i] += knn[i][j].first / nearest;
    }
    double cloud_mean = 0;
    for (double d : mean_dist) cloud_mean += d / n;
    std::vector<double> pro(n);
    for (std::size_t i = 0; i < n; ++i) {
        double d_bar = scale == DensityScale::Point ? mean_dist[i] : cloud_mean;
        if (scale == DensityScale::Neighborhood) {
            d_bar = 0;
            for (const auto& q : knn[i]) d_bar += mean_dist[q.second] / k;
        }
        int counted = k;
        if (scale == DensityScale::Surroundings) {
            std::vector<double> around;
            for (const auto& q : knn[i]) around.push_back(spacing[q.second]);
            std::sort(around.begin(), around.end());
            d_bar = around[std::max(1, k / kSurroundingsRankDivisor) - 1];
            counted = std::min(k, kSpacingNeighbors);
        }
        auto eq2 = [&](double scale_bar) {
            double density = 0;
            for (int j = 0; j < counted; ++j) density += std::exp(-knn[i][j].first / scale_bar);
            return 1.0 - density / counted;
        };
        pro[i] = eq2(d_bar);
        if (scale == DensityScale::Surroundings && pro[i] >= kDenseSurfaceCandidate &&
            onPlaneOfDensest(xyz, i, knn[i], spacing, d_bar, std::max(1, k / kSurroundingsRankDivisor)))
            pro[i] = eq2(spacing[i]);
    }
    return pro;
}

}  // namespace

TEST(Stage1Blocks, ManySmallBlocksGiveTheDirectDefinition) {
    auto xyz = pco_test::noisySphere(3000, 0.01, 11);
    for (int i = 0; i < 40; ++i) pco_test::append(xyz, 0.05 * i - 1.0, 1.3, 0.1 * (i % 5));
    const KnnIndex index(view(xyz));
    for (DensityScale scale :
         {DensityScale::Neighborhood, DensityScale::Global, DensityScale::Point, DensityScale::Surroundings}) {
        DensityParams params;
        params.k_neighbors = 30;
        params.density_scale = scale;
        params.num_threads = 2;
        const auto expected = directProbability(xyz, params.k_neighbors, scale);
        for (std::size_t block : {std::size_t(97), std::size_t(1000), std::size_t(5000)}) {
            const auto by_position = detail::runStage1(params, index, kGraphNeighbors, 0.0, {}, 0, 100, nullptr, nullptr, block);
            const auto pro = detail::toCallerOrder(by_position.density.probability, index);
            for (std::size_t i = 0; i < expected.size(); ++i)
                ASSERT_NEAR(pro[i], expected[i], 1e-12) << "point " << i << ", blocks of " << block << ", scale "
                                                        << static_cast<int>(scale);
        }
    }
}

namespace {

/// Records what the traversal hands over, and checks at each finish that every neighbour was measured.
class RecordingVisitor : public detail::NeighbourVisitor {
public:
    RecordingVisitor(std::size_t n, int k) : k_(k), visits(n, 0), finishes(n, 0), statistic(n, -1.0), first(n) {}

    void visit(std::size_t s, const std::uint32_t* positions, const double* dist) override {
        ++visits[s];
        first[s] = positions[0];
        statistic[s] = dist[k_ - 1];
        for (int j = 1; j < k_; ++j)
            if (dist[j] < dist[j - 1]) unsorted = true;
    }
    bool finishesFromNeighbours() const override { return true; }
    bool measured(std::size_t s) const override { return statistic[s] >= 0.0; }
    void measure(std::size_t s, const std::uint32_t*, const double* dist) override { statistic[s] = dist[k_ - 1]; }
    void finish(std::size_t s, const std::uint32_t* positions, double*) override {
        ++finishes[s];
        for (int j = 0; j < k_; ++j)
            if (!measured(positions[j])) unmeasured_neighbour = true;
    }

    int k_;
    std::vector<int> visits, finishes;
    std::vector<double> statistic;
    std::vector<std::uint32_t> first;
    bool unsorted = false, unmeasured_neighbour = false;
};

}  // namespace

TEST(NeighbourBlocks, VisitEveryPointOnceAndFinishItOnceItsNeighboursAreMeasured) {
    const auto xyz = pco_test::noisySphere(4000, 0.01, 12);
    const KnnIndex index(view(xyz));
    const int k = 20;
    for (std::size_t block : {std::size_t(50), std::size_t(1024), std::size_t(4000)}) {
        RecordingVisitor visitor(index.size(), k);
        detail::Progress pass({}, index.size(), 0, 100);
        detail::visitNeighbourBlocks(index, k, block, 2, pass, visitor);
        EXPECT_TRUE(std::all_of(visitor.visits.begin(), visitor.visits.end(), [](int v) { return v == 1; }));
        EXPECT_TRUE(std::all_of(visitor.finishes.begin(), visitor.finishes.end(), [](int v) { return v == 1; }));
        EXPECT_FALSE(visitor.unsorted);
        EXPECT_FALSE(visitor.unmeasured_neighbour) << "blocks of " << block;
        // The neighbours are the index's own, whatever the bound from the previous search.
        std::vector<std::uint32_t> positions(k), scratch(k + 1);
        std::vector<double> dist_sq(k), scratch_dist_sq(k + 1);
        for (std::size_t s = 0; s < index.size(); s += 97) {
            index.neighborsOfPosition(s, k, positions.data(), dist_sq.data(), scratch.data(), scratch_dist_sq.data());
            ASSERT_EQ(visitor.first[s], positions[0]);
            ASSERT_DOUBLE_EQ(visitor.statistic[s], std::sqrt(dist_sq[k - 1]));
        }
    }
}
