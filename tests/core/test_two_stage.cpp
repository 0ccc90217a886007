// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include <gtest/gtest.h>

#include "pco/plane_projection.h"
#include "pco/two_stage.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::view;

namespace {

/// A noisy sphere with a ring of far points and a detached blob: stage 1 removes both.
std::vector<double> sphereWithOutliers() {
    auto xyz = pco_test::noisySphere(6000, 0.002, 21);
    // 40 strays between radius 1.2 and 1.6, then a blob of 20 points above the pole.
    for (int i = 0; i < 40; ++i) {
        const double r = 1.2 + 0.01 * i, a = 0.157 * i, z = 0.3 - 0.015 * i;
        pco_test::append(xyz, r * std::cos(a), r * std::sin(a), z);
    }
    std::mt19937 rng(24);
    std::normal_distribution<double> g(0.0, 0.01);
    for (int i = 0; i < 20; ++i) pco_test::append(xyz, g(rng), g(rng), 1.8 + g(rng));
    return xyz;
}

}  // namespace

TEST(TwoStage, EqualsStageOneThenProjectionOfTheKeptPoints) {
    const auto xyz = sphereWithOutliers();
    const DensityParams density;
    const PlaneParams plane;
    const TwoStageResult result = removeOutliersTwoStage(view(xyz), density, 0.0, plane, true);

    const DensityResult expected_density = localDensity(view(xyz), density);
    EXPECT_EQ(result.density.probability, expected_density.probability);
    EXPECT_EQ(result.density.detached, expected_density.detached);
    EXPECT_EQ(result.threshold, automaticThreshold(expected_density.probability, density.density_scale));
    const auto mask = outlierMask(expected_density, result.threshold);
    EXPECT_EQ(result.outliers, mask);
    EXPECT_EQ(result.reasons, outlierReasons(expected_density, result.threshold));
    for (std::size_t i = 6000; i < mask.size(); ++i) EXPECT_TRUE(mask[i]) << i;

    std::vector<double> kept;
    for (std::size_t i = 0; i < mask.size(); ++i)
        if (!mask[i]) kept.insert(kept.end(), xyz.begin() + 3 * i, xyz.begin() + 3 * i + 3);
    const auto projected = projectToLocalPlanes(view(kept), plane).xyz;
    ASSERT_EQ(result.kept_xyz.size(), projected.size());
    for (std::size_t i = 0; i < projected.size(); ++i) EXPECT_NEAR(result.kept_xyz[i], projected[i], 1e-12);
    std::size_t moved = 0;
    for (std::size_t i = 0; i < kept.size(); i += 3)
        moved += !std::equal(&kept[i], &kept[i] + 3, &result.kept_xyz[i]);
    EXPECT_EQ(result.projected, moved);
    EXPECT_GT(moved, 0u);
}

TEST(TwoStage, WithoutProjectionReturnsTheKeptInputPoints) {
    const auto xyz = sphereWithOutliers();
    const TwoStageResult result = removeOutliersTwoStage(view(xyz), DensityParams{}, 0.0, PlaneParams{}, false);
    std::vector<double> kept;
    for (std::size_t i = 0; i < result.outliers.size(); ++i)
        if (!result.outliers[i]) kept.insert(kept.end(), xyz.begin() + 3 * i, xyz.begin() + 3 * i + 3);
    EXPECT_EQ(result.kept_xyz, kept);
}

TEST(TwoStage, ManyRemovedNeighboursFallBackToAWiderSearch) {
    // A dense stack of duplicates right next to the sphere surface is one component, detached only
    // when small; with a huge min_component_size nothing is kept but the sphere, and surface points
    // beside the removed stack must look past it for kept neighbours.
    auto xyz = pco_test::noisySphere(3000, 0.002, 22);
    for (int i = 0; i < 60; ++i) pco_test::append(xyz, 1.0, 0.0, 0.0);
    DensityParams density;
    density.min_component_size = 100;
    const TwoStageResult result = removeOutliersTwoStage(view(xyz), density, 0.99, PlaneParams{}, true);
    std::vector<double> kept;
    for (std::size_t i = 0; i < result.outliers.size(); ++i)
        if (!result.outliers[i]) kept.insert(kept.end(), xyz.begin() + 3 * i, xyz.begin() + 3 * i + 3);
    const auto projected = projectToLocalPlanes(view(kept), PlaneParams{}).xyz;
    ASSERT_EQ(result.kept_xyz.size(), projected.size());
    for (std::size_t i = 0; i < projected.size(); ++i) EXPECT_NEAR(result.kept_xyz[i], projected[i], 1e-12);
}

TEST(TwoStage, RejectsBadParameters) {
    const auto xyz = pco_test::noisySphere(100, 0.002, 23);
    PlaneParams plane;
    EXPECT_THROW(removeOutliersTwoStage(view(xyz), DensityParams{}, 1.5, plane, true), std::invalid_argument);
    EXPECT_THROW(removeOutliersTwoStage(view(xyz), DensityParams{}, -0.5, plane, true), std::invalid_argument);
    plane.k_neighbors = 2;
    EXPECT_THROW(removeOutliersTwoStage(view(xyz), DensityParams{}, 0.0, plane, true), std::invalid_argument);
    EXPECT_NO_THROW(removeOutliersTwoStage(view(xyz), DensityParams{}, 0.0, plane, false));
    plane.k_neighbors = 10;
    // δ = 0.01 removes nearly everything: too few points are left for stage 2.
    EXPECT_THROW(removeOutliersTwoStage(view(xyz), DensityParams{}, 0.01, plane, true), std::invalid_argument);
    EXPECT_TRUE(removeOutliersTwoStage(PointsView{}, DensityParams{}, 0.0, plane, true).kept_xyz.empty());
}
