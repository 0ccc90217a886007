// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "pco/density_outliers.h"
#include "pco/viewpoint_estimate.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::view;

namespace {

double distanceTo(const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

TEST(ViewpointEstimate, TheStationOfAScanIsFoundAndJudgesItsVeilPointsAsTheTrueOne) {
    // The ground seen from 2.6 on: ranges from 2.6 to 10.
    const std::array<double, 3> station{3.0, -2.0, 1.0};
    std::vector<double> is_veil;
    const std::vector<double> xyz = pco_test::stationScan(station, &is_veil, -150);
    const DensityResult estimated = localDensity(view(xyz), DensityParams{});
    const ViewpointEstimate& estimate = estimated.viewpoint_estimate;
    ASSERT_TRUE(estimate.found) << "spread " << estimate.spread << ", range ratio " << estimate.range_ratio;
    // The ground's nearest gaps, along its rows, are one step times the range's horizontal part: the fit
    // leans 0.7 towards the ground.
    EXPECT_LT(distanceTo(estimate.position, station), 1.0);
    EXPECT_LT(estimate.spread, 0.5 * kViewpointMaxSpread);
    EXPECT_GT(estimate.range_ratio, kViewpointMinRangeRatio);
    DensityParams given;
    given.use_viewpoint = true;
    given.viewpoint = station;
    const DensityResult truth = localDensity(view(xyz), given);
    EXPECT_NEAR(estimated.angular_step, truth.angular_step, 0.2 * truth.angular_step);
    int veil_estimated = 0, veil_true = 0, surface_veil = 0;
    for (std::size_t i = 0; i < is_veil.size(); ++i) {
        (is_veil[i] > 0 ? veil_estimated : surface_veil) += estimated.veil[i];
        veil_true += is_veil[i] > 0 && truth.veil[i];
    }
    EXPECT_EQ(surface_veil, 0);
    EXPECT_GE(veil_estimated, veil_true - 1) << "of 20 mixed pixels";
    EXPECT_GE(veil_true, 15);
}

TEST(ViewpointEstimate, EvenlySampledCloudsHaveNoStation) {
    for (const std::vector<double>& xyz : {pco_test::noisySphere(3000, 0.002, 4), pco_test::noisyPlane(3000, 0.001, 5)}) {
        const DensityResult result = localDensity(view(xyz), DensityParams{});
        EXPECT_FALSE(result.viewpoint_estimate.found);
        EXPECT_GT(result.viewpoint_estimate.spread, 4 * kViewpointMaxSpread);
        EXPECT_TRUE(result.veil.empty());
        EXPECT_EQ(result.angular_step, 0.0);
    }
}

TEST(ViewpointEstimate, AGivenViewpointOrAWindowIsNotEstimated) {
    const std::vector<double> xyz = pco_test::stationScan({0.0, 0.0, 0.0}, nullptr, -150);
    DensityParams given;
    given.use_viewpoint = true;
    given.viewpoint = {0.0, 0.0, 0.0};
    EXPECT_FALSE(localDensity(view(xyz), given).viewpoint_estimate.found);
    const std::vector<double> margin(xyz.size() / 3, std::numeric_limits<double>::infinity());
    const DensityResult window = localDensity({xyz.data(), xyz.size() / 3, margin.data()}, DensityParams{});
    EXPECT_FALSE(window.viewpoint_estimate.found);
    EXPECT_TRUE(window.veil.empty());
}

TEST(ViewpointEstimate, TooFewGapsOrNoneFitNothing) {
    const std::vector<double> xyz = pco_test::stationScan({0.0, 0.0, 0.0});
    const std::vector<double> no_gaps(xyz.size() / 3, 0.0);
    EXPECT_FALSE(estimateViewpoint(view(xyz), no_gaps.data()).found);
    EXPECT_TRUE(std::isinf(estimateViewpoint(view(xyz), no_gaps.data()).spread));
    const std::vector<double> gaps(9, 0.01);
    EXPECT_FALSE(estimateViewpoint({xyz.data(), 9}, gaps.data()).found);
}
