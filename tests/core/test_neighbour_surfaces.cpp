// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// White-box: stage 2's vote of the neighbours' surfaces (detail::ontoNeighbourSurfaces) on hand-made fits.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "plane_fit.h"

using namespace pco;

namespace {

/// A point at the origin and six neighbours on a ring of radius 1 around the foot of the origin at \p height below
/// it, each fitted with the plane z = −height of residual σ \p sigma reaching 2; the point's own fit is as smooth.
struct Vote {
    explicit Vote(double height, double sigma = 0.01) {
        xyz = {0.0, 0.0, 0.0};
        for (int j = 0; j < 6; ++j) {
            xyz.insert(xyz.end(), {std::cos(j * M_PI / 3), std::sin(j * M_PI / 3), -height});
            detail::PlaneFit fit;
            fit.variation = 1e-4;
            fit.normal = Eigen::Vector3d::UnitZ();
            fit.sigma_sq = sigma * sigma;
            fit.reach_sq = 4.0;
            fits.push_back(fit);
            neighbors.push_back(static_cast<std::uint32_t>(j + 1));
        }
        own.variation = 1e-4;
        own.sigma_sq = sigma * sigma;
        own.reach_sq = 4.0;
    }
    /// Whether the point moves, and where to (\p out).
    bool moves(double* out) {
        const PointsView points{xyz.data(), xyz.size() / 3};
        const auto fitOf = [&](std::uint32_t position) { return &fits[position - 1]; };
        return detail::ontoNeighbourSurfaces(points, 0, own, neighbors.data(), static_cast<int>(neighbors.size()),
                                             fitOf, out);
    }
    std::vector<double> xyz;
    std::vector<detail::PlaneFit> fits;
    std::vector<std::uint32_t> neighbors;
    detail::PlaneFit own;
};

}  // namespace

TEST(NeighbourSurfaces, APointAFewSigmasOffItsNeighboursSurfacesMovesOntoThem) {
    Vote vote(0.07);  // 7 σ above
    double out[3];
    ASSERT_TRUE(vote.moves(out));
    EXPECT_NEAR(out[2], -0.07, 1e-12);
    EXPECT_DOUBLE_EQ(out[0], 0.0);
}

TEST(NeighbourSurfaces, APointWithinThreeSigmasStays) {
    Vote vote(0.025);
    double out[3];
    EXPECT_FALSE(vote.moves(out));
}

TEST(NeighbourSurfaces, APointFarOffItsNeighboursSurfacesIsOnASurfaceOfItsOwnAndStays) {
    // 40 σ: a frame in front of a wall, a ledge, a step: the point fits its own surface.
    Vote vote(0.4);
    double out[3];
    EXPECT_FALSE(vote.moves(out));
    Vote within(0.19);  // 19 σ: still a pulled group's distance
    EXPECT_TRUE(within.moves(out));
}

TEST(NeighbourSurfaces, MostVotersMustHaveItOff) {
    Vote vote(0.07);
    for (int j = 0; j < 3; ++j) vote.xyz[3 * (j + 1) + 2] = 0.0;  // three of six see it on their surface
    double out[3];
    EXPECT_FALSE(vote.moves(out));
    vote.xyz[3 * 1 + 2] = -0.07;  // four of six have it off
    EXPECT_TRUE(vote.moves(out));
}

TEST(NeighbourSurfaces, RougherNeighboursDoNotVote) {
    Vote vote(0.07);
    for (int j = 0; j < 4; ++j) vote.fits[j].variation = 2e-4;  // rougher than the point's own: two voters left
    double out[3];
    EXPECT_FALSE(vote.moves(out));
}
