// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "pco/density_outliers.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::view;

namespace {

const DensityScale kAllScales[] = {DensityScale::Neighborhood, DensityScale::Global, DensityScale::Point};

/// 2000 points on a noisy unit square, then 10 points far above it (indices 2000..2009).
std::vector<double> planeWithFarPoints() {
    auto xyz = pco_test::noisyPlane(2000, 0.002, 3);
    for (int i = 0; i < 10; ++i) pco_test::append(xyz, 0.1 * i, 0.5, 0.3 + 0.05 * i);
    return xyz;
}

std::vector<std::size_t> flagged(const std::vector<std::uint8_t>& mask) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < mask.size(); ++i)
        if (mask[i]) out.push_back(i);
    return out;
}

}  // namespace

TEST(OutlierProbability, AutomaticThresholdFlagsExactlyTheFarPoints) {
    const auto xyz = planeWithFarPoints();
    for (DensityScale scale : {DensityScale::Neighborhood, DensityScale::Global}) {
        DensityParams params;
        params.density_scale = scale;
        const auto pro = outlierProbability(view(xyz), params);
        const auto outliers = flagged(thresholdMask(pro, automaticThreshold(pro)));
        std::vector<std::size_t> expected;
        for (std::size_t i = 2000; i < 2010; ++i) expected.push_back(i);
        EXPECT_EQ(outliers, expected) << "scale " << static_cast<int>(scale);
    }
}

TEST(OutlierProbability, IsolatedClusterIsFlagged) {
    auto xyz = pco_test::noisyPlane(3000, 0.002, 4);
    for (int i = 0; i < 8; ++i) pco_test::append(xyz, 0.5 + 0.003 * i, 0.5, 0.4);  // a tight blob
    DensityParams params;
    params.k_neighbors = 20;
    const auto pro = outlierProbability(view(xyz), params);
    const auto mask = thresholdMask(pro, automaticThreshold(pro));
    for (std::size_t i = 3000; i < 3008; ++i) EXPECT_TRUE(mask[i]) << i << " pro " << pro[i];
    EXPECT_LE(flagged(mask).size(), 3008u * 0.01 + 8);
}

TEST(OutlierProbability, LiteralReadingIsScaleFreeAndBounded) {
    const auto xyz = planeWithFarPoints();
    DensityParams params;
    params.density_scale = DensityScale::Point;
    const auto pro = outlierProbability(view(xyz), params);
    for (double p : pro) {
        EXPECT_GE(p, 0.0);
        EXPECT_LE(p, 1.0 - std::exp(-1.0) + 1e-12);
    }
    std::vector<double> scaled(xyz);
    for (double& c : scaled) c *= 1000.0;
    const auto pro_scaled = outlierProbability(view(scaled), params);
    for (std::size_t i = 0; i < pro.size(); ++i) EXPECT_NEAR(pro[i], pro_scaled[i], 1e-12);
}

TEST(OutlierProbability, EquidistantNeighboursGiveOneMinusInverseE) {
    // Centre of a regular octahedron: 6 neighbours at distance 1, d̄ = 1.
    std::vector<double> xyz;
    pco_test::append(xyz, 0, 0, 0);
    for (int axis = 0; axis < 3; ++axis)
        for (double s : {-1.0, 1.0}) {
            double p[3] = {0, 0, 0};
            p[axis] = s;
            pco_test::append(xyz, p[0], p[1], p[2]);
        }
    DensityParams params;
    params.k_neighbors = 6;
    params.density_scale = DensityScale::Point;
    EXPECT_NEAR(outlierProbability(view(xyz), params)[0], 1.0 - std::exp(-1.0), 1e-15);
}

TEST(OutlierProbability, DuplicateStacksAreDensestNotUndefined) {
    std::vector<double> xyz;
    for (int i = 0; i < 30; ++i) pco_test::append(xyz, 1, 1, 1);
    for (DensityScale scale : kAllScales) {
        DensityParams params;
        params.k_neighbors = 10;
        params.density_scale = scale;
        for (double p : outlierProbability(view(xyz), params)) EXPECT_EQ(p, 0.0);
    }
}

TEST(OutlierProbability, ResultDoesNotDependOnThreadCount) {
    const auto xyz = planeWithFarPoints();
    for (DensityScale scale : kAllScales) {
        DensityParams one, many;
        one.density_scale = many.density_scale = scale;
        one.num_threads = 1;
        many.num_threads = 4;
        EXPECT_EQ(outlierProbability(view(xyz), one), outlierProbability(view(xyz), many));
    }
}

TEST(OutlierProbability, EmptyCloudGivesEmptyResult) {
    EXPECT_TRUE(outlierProbability(PointsView{}, DensityParams{}).empty());
}

TEST(OutlierProbability, RejectsBadK) {
    const auto xyz = pco_test::noisyPlane(20, 0.01, 5);
    for (int k : {0, -3, 20, 1000}) {
        DensityParams params;
        params.k_neighbors = k;
        EXPECT_THROW(outlierProbability(view(xyz), params), std::invalid_argument) << k;
    }
    DensityParams params;
    params.k_neighbors = 19;
    EXPECT_EQ(outlierProbability(view(xyz), params).size(), 20u);
}

TEST(OutlierProbability, RejectsNonFinitePoints) {
    auto xyz = pco_test::noisyPlane(100, 0.01, 6);
    xyz[30] = std::numeric_limits<double>::quiet_NaN();
    DensityParams params;
    params.k_neighbors = 10;
    EXPECT_THROW(outlierProbability(view(xyz), params), std::invalid_argument);
}

TEST(OutlierProbability, ProgressCanCancel) {
    const auto xyz = planeWithFarPoints();
    int calls = 0;
    const ProgressFn stop_at_ten = [&](int percent) { ++calls; return percent < 10; };
    EXPECT_THROW(outlierProbability(view(xyz), DensityParams{}, stop_at_ten), Cancelled);
    EXPECT_GT(calls, 0);
    EXPECT_LE(calls, 101);
}

TEST(AutomaticThreshold, IsRobustToTheOutliersThemselves) {
    std::vector<double> pro(1000, 0.6);
    for (int i = 0; i < 1000; ++i) pro[i] += 0.001 * (i % 10);
    const double clean = automaticThreshold(pro);
    for (int i = 0; i < 50; ++i) pro.push_back(0.99);
    EXPECT_NEAR(automaticThreshold(pro), clean, 0.005);
    EXPECT_GT(clean, 0.609);
    EXPECT_LT(clean, 0.99);
    EXPECT_EQ(automaticThreshold({}), 1.0);
}

TEST(ThresholdMask, FlagsAtOrAboveThreshold) {
    const auto mask = thresholdMask({0.1, 0.5, 0.7}, 0.5);
    EXPECT_EQ(mask, (std::vector<std::uint8_t>{0, 1, 1}));
}
