// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "pco/knn_index.h"
#include "test_clouds.h"

using pco::KnnIndex;
using pco_test::view;

namespace {

std::vector<double> bruteForceDistSq(const std::vector<double>& xyz, std::size_t i) {
    std::vector<double> d;
    for (std::size_t j = 0; j < xyz.size() / 3; ++j) {
        if (j == i) continue;
        double s = 0;
        for (int c = 0; c < 3; ++c) s += (xyz[3 * i + c] - xyz[3 * j + c]) * (xyz[3 * i + c] - xyz[3 * j + c]);
        d.push_back(s);
    }
    std::sort(d.begin(), d.end());
    return d;
}

}  // namespace

TEST(KnnIndex, MatchesBruteForceAndExcludesSelf) {
    const auto xyz = pco_test::noisyPlane(500, 0.05, 1);
    KnnIndex index(view(xyz));
    const int k = 12;
    std::vector<std::uint32_t> idx(k), sidx(k + 1);
    std::vector<double> d(k), sd(k + 1);
    for (std::size_t i = 0; i < 500; i += 7) {
        ASSERT_EQ(index.neighborsOf(i, k, idx.data(), d.data(), sidx.data(), sd.data()), k);
        const auto expected = bruteForceDistSq(xyz, i);
        for (int j = 0; j < k; ++j) {
            EXPECT_NE(idx[j], i);
            EXPECT_NEAR(d[j], expected[j], 1e-15);
        }
    }
}

TEST(KnnIndex, DuplicatesAreNeighboursButSelfIsNot) {
    std::vector<double> xyz;
    for (int i = 0; i < 5; ++i) pco_test::append(xyz, 1, 2, 3);
    pco_test::append(xyz, 4, 5, 6);
    KnnIndex index(view(xyz));
    std::vector<std::uint32_t> idx(5), sidx(6);
    std::vector<double> d(5), sd(6);
    for (std::uint32_t i = 0; i < 5; ++i) {
        ASSERT_EQ(index.neighborsOf(i, 5, idx.data(), d.data(), sidx.data(), sd.data()), 5);
        EXPECT_EQ(std::count(idx.begin(), idx.end(), i), 0);
        EXPECT_EQ(std::count(d.begin(), d.end(), 0.0), 4);
        EXPECT_EQ(idx[4], 5u);
    }
}

TEST(KnnIndex, RejectsNonFiniteCoordinates) {
    auto xyz = pco_test::noisyPlane(10, 0.0, 2);
    xyz[4] = std::numeric_limits<double>::quiet_NaN();
    xyz[8] = std::numeric_limits<double>::infinity();
    try {
        KnnIndex index(view(xyz));
        FAIL() << "no exception";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("2 coordinates"), std::string::npos) << e.what();
    }
}

TEST(KnnIndex, EmptyIndexFindsNothing) {
    KnnIndex index(pco::PointsView{});
    const double q[3] = {0, 0, 0};
    std::uint32_t idx[1];
    double d[1];
    EXPECT_EQ(index.size(), 0u);
    EXPECT_EQ(index.query(q, 1, idx, d), 0);
}

TEST(KnnIndex, TriangleBoundLeavesNeighboursUnchanged) {
    auto xyz = pco_test::noisyPlane(2000, 0.05, 5);
    for (int i = 0; i < 4; ++i) pco_test::append(xyz, 0.5, 0.5, 0.0);  // a stack of duplicates: zero radii
    KnnIndex index(view(xyz));
    const pco::PointsView points = index.orderedPoints();
    const int k = 3;
    std::vector<std::uint32_t> plain(k), bounded(k), scratch(k + 1);
    std::vector<double> plain_d(k), bounded_d(k), scratch_d(k + 1);
    for (std::size_t s = 1; s < points.size; ++s) {
        index.neighborsOfPosition(s - 1, k, plain.data(), plain_d.data(), scratch.data(), scratch_d.data());
        const double bound_sq = pco::kNearestBoundSq(points.point(s), points.point(s - 1), plain_d[k - 1]);
        index.neighborsOfPosition(s, k, plain.data(), plain_d.data(), scratch.data(), scratch_d.data());
        ASSERT_EQ(index.neighborsOfPosition(s, k, bounded.data(), bounded_d.data(), scratch.data(), scratch_d.data(),
                                            bound_sq),
                  k);
        EXPECT_EQ(bounded_d, plain_d) << "position " << s;
        EXPECT_EQ(bounded, plain) << "position " << s;
    }
}
