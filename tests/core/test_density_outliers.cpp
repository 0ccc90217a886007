// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "pco/density_outliers.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::view;

namespace {

const DensityScale kAllScales[] = {DensityScale::Neighborhood, DensityScale::Global, DensityScale::Point,
                                   DensityScale::Surroundings};

DensityParams withScale(DensityScale scale) {
    DensityParams params;
    params.density_scale = scale;
    return params;
}

/// Rays from the origin 0.004 rad apart (100 columns × 75 rows) onto a wall 10 away, the half with azimuth ≥ 0
/// blocked by a plate 6 away, 2 mm of range noise; on columns \p first to \p last of the depth edge (50 is the
/// plate's first), 80 % of the pixels are mixed, at random ranges between plate and wall. Appends to \p xyz and
/// \p mixed (1 for the mixed pixels).
void appendDepthEdge(std::vector<double>& xyz, std::vector<std::uint8_t>& mixed, unsigned seed, int first, int last) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> noise(0.0, 0.002);
    for (int row = 0; row < 75; ++row)
        for (int column = 0; column < 100; ++column) {
            const double az = 0.004 * (column - 50), el = 0.004 * (row - 37);
            const double dx = std::cos(el) * std::cos(az), dy = std::cos(el) * std::sin(az), dz = std::sin(el);
            const bool is_mixed = column >= first && column <= last && u(rng) < 0.8;
            double t = (az >= 0 ? 6.0 : 10.0) / dx;
            if (is_mixed) t = (6.0 + (0.15 + 0.7 * u(rng)) * 4.0) / dx;
            t += noise(rng);
            pco_test::append(xyz, t * dx, t * dy, t * dz);
            mixed.push_back(is_mixed);
        }
}

/// Stage 1's veil points with the viewpoint at the origin, and the points, per kind of \p kind (0 surface, 1 mixed
/// pixel, 2 bar).
struct VeilByKind {
    std::size_t found[3] = {0, 0, 0};
    std::size_t total[3] = {0, 0, 0};
};

VeilByKind veilByKind(const std::vector<double>& xyz, const std::vector<std::uint8_t>& kind) {
    DensityParams params;
    params.use_viewpoint = true;
    const DensityResult result = localDensity(view(xyz), params);
    VeilByKind counts;
    for (std::size_t i = 0; i < kind.size(); ++i) {
        ++counts.total[kind[i]];
        counts.found[kind[i]] += result.veil[i];
    }
    return counts;
}

/// A scanner-like grid patch of nx × ny points \p step apart from (x0, y0) in the plane z = 0, with
/// Gaussian noise of \p noise in z, and in x and y too when \p jitter_xy.
void appendPatch(std::vector<double>& xyz, std::mt19937& rng, int nx, int ny, double x0, double y0, double step,
                 double noise, bool jitter_xy) {
    std::normal_distribution<double> jitter(0.0, noise);
    for (int i = 0; i < nx; ++i)
        for (int j = 0; j < ny; ++j) {
            if (jitter_xy)
                pco_test::append(xyz, x0 + step * i + jitter(rng), y0 + step * j + jitter(rng), jitter(rng));
            else
                pco_test::append(xyz, x0 + step * i, y0 + step * j, jitter(rng));
        }
}

/// A flat square of 80 × 80 scan points 0.01 apart at z = 0 (noise 0.0005), drawn from \p rng.
std::vector<double> flatSquare(std::mt19937& rng) {
    std::vector<double> xyz;
    appendPatch(xyz, rng, 80, 80, 0.0, 0.0, 0.01, 0.0005, false);
    return xyz;
}

/// \p count strays spread evenly over a column above flatSquare, from 0.1 to 0.1 + \p height over it.
void appendStraysAbove(std::vector<double>& xyz, std::mt19937& rng, int count, double height) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < count; ++i) pco_test::append(xyz, 0.8 * u(rng), 0.8 * u(rng), 0.1 + height * u(rng));
}

/// Stage 1 at its defaults and its automatic δ: each point's reason.
std::vector<OutlierReason> defaultReasons(const std::vector<double>& xyz, DensityResult& result) {
    result = localDensity(view(xyz), DensityParams{});
    return outlierReasons(result, automaticThreshold(result.probability, DensityScale::Surroundings));
}

/// 2000 points on a noisy unit sphere, then 10 points well off it (indices 2000..2009).
std::vector<double> sphereWithFarPoints() {
    auto xyz = pco_test::noisySphere(2000, 0.002, 3);
    for (int i = 0; i < 10; ++i) pco_test::append(xyz, 0.15 * i - 0.7, 0.1, 0.2 * (i % 3) - 0.2);
    return xyz;
}

std::vector<std::size_t> flagged(const std::vector<std::uint8_t>& mask) {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < mask.size(); ++i)
        if (mask[i]) out.push_back(i);
    return out;
}

/// A leaf of a tree crown: a disc, randomly turned.
struct Leaf {
    Eigen::Vector3d centre, normal;
};

/// \p count leaves filling a ball of radius 1 around \p centre.
std::vector<Leaf> crownOfLeaves(std::mt19937& rng, int count, const Eigen::Vector3d& centre) {
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Leaf> leaves;
    for (int l = 0; l < count; ++l) {
        Eigen::Vector3d v(g(rng), g(rng), g(rng)), n(g(rng), g(rng), g(rng));
        leaves.push_back({centre + v.normalized() * std::cbrt(u(rng)), n.normalized()});
    }
    return leaves;
}

/// Whether the ray from the origin along \p d meets one of the \p leaves (discs of \p radius) nearer than \p t,
/// which becomes the nearest such range.
bool nearerLeaf(const std::vector<Leaf>& leaves, double radius, const Eigen::Vector3d& d, double& t) {
    bool hit = false;
    for (const Leaf& leaf : leaves) {
        const double along = leaf.normal.dot(d);
        if (std::abs(along) < 1e-9) continue;
        const double at = leaf.normal.dot(leaf.centre) / along;
        if (at > 0.0 && at < t && (at * d - leaf.centre).norm() <= radius) {
            t = at;
            hit = true;
        }
    }
    return hit;
}

/// flatSquare (a plane sampled 0.01 apart) and a wire 0.3 above it hit every 0.06 (a scanner's rows crossing a thin
/// wire), its 12 points last.
std::vector<double> dashedWireOverAPlane(std::mt19937& rng) {
    std::vector<double> xyz = flatSquare(rng);
    std::normal_distribution<double> noise(0.0, 0.001);
    for (int d = 0; d < 12; ++d) pco_test::append(xyz, 0.07 + 0.06 * d, 0.4 + noise(rng), 0.3 + noise(rng));
    return xyz;
}

}  // namespace

TEST(LocalDensity, FarPointsScoreHighestAndAreFlaggedWithTheNeighborhoodScale) {
    const auto xyz = sphereWithFarPoints();
    const auto pro = localDensity(view(xyz), withScale(DensityScale::Neighborhood)).probability;
    const double highest_inlier = *std::max_element(pro.begin(), pro.begin() + 2000);
    const double lowest_outlier = *std::min_element(pro.begin() + 2000, pro.end());
    EXPECT_GT(lowest_outlier, highest_inlier + 0.1);
    const auto mask = outlierMask({pro, {}}, automaticThreshold(pro, DensityScale::Neighborhood));
    for (std::size_t i = 2000; i < 2010; ++i) EXPECT_TRUE(mask[i]) << i;
    EXPECT_LE(flagged(mask).size(), 10u + 2000u / 200);  // at most 0.5 % of the sphere
}

TEST(LocalDensity, SurroundingsFlagStraysAndKeepASparserSurfaceNearby) {
    // Scanner-like grids: a patch sampled at 0.02, one 8 times sparser 1.8 beside it (a farther
    // object), and 20 strays 0.3 above the dense patch, 0.25 apart.
    std::mt19937 rng(5);
    std::vector<double> xyz;
    appendPatch(xyz, rng, 60, 60, 0.0, 0.0, 0.02, 0.002, true);
    appendPatch(xyz, rng, 20, 20, 3.0, 0.0, 0.16, 0.016, false);
    const std::size_t surface = xyz.size() / 3;
    for (int i = 0; i < 20; ++i) pco_test::append(xyz, 0.1 + 0.25 * (i % 5), 0.1 + 0.25 * (i / 5), 0.3);
    DensityResult result;
    const auto reasons = defaultReasons(xyz, result);
    int surface_flagged = 0;
    for (std::size_t i = 0; i < surface; ++i) surface_flagged += reasons[i] != OutlierReason::Kept;
    EXPECT_EQ(surface_flagged, 0);
    for (std::size_t i = surface; i < surface + 20; ++i)
        EXPECT_EQ(reasons[i], OutlierReason::Sparse) << i << " pro " << result.probability[i];
}

TEST(LocalDensity, SurroundingsKeepTheSparseSideOfADensityGradient) {
    // A patch sampled at 0.02 continued in its plane, with the same noise, by one sampled at 0.16: the
    // sparse rows next to the dense patch see it as their surroundings, but lie on its plane. Without
    // the dense-surface check (kDenseSurfaceCandidate above 1) they lose 28 of their 160 points, with it
    // 17: the rows farther from the dense patch than its own extent still go, as its plane's tilt is
    // uncertain there (README, "Limits").
    std::mt19937 rng(5);
    std::vector<double> xyz;
    appendPatch(xyz, rng, 60, 60, 0.0, 0.0, 0.02, 0.002, true);
    const std::size_t dense = xyz.size() / 3;
    appendPatch(xyz, rng, 8, 20, 0.0, 1.34, 0.16, 0.002, false);
    const std::size_t surface = xyz.size() / 3;
    for (int i = 0; i < 3; ++i) pco_test::append(xyz, 0.3 + 0.6 * (i % 2), 1.8 + 1.2 * i, 0.8);  // strays above the sparse side
    DensityResult result;
    const auto reasons = defaultReasons(xyz, result);
    int sparse_side_removed = 0, dense_removed = 0;
    for (std::size_t i = 0; i < dense; ++i) dense_removed += reasons[i] != OutlierReason::Kept;
    for (std::size_t i = dense; i < surface; ++i) sparse_side_removed += reasons[i] != OutlierReason::Kept;
    EXPECT_EQ(dense_removed, 0);
    EXPECT_LE(sparse_side_removed, 22);
    for (std::size_t i = surface; i < surface + 3; ++i)
        EXPECT_EQ(reasons[i], OutlierReason::Sparse) << i << " pro " << result.probability[i];
}

TEST(LocalDensity, SurroundingsKeepTheSparseSideOfACurvedDensityGradient) {
    // A unit sphere (a Fibonacci lattice, noise-free) sampled densely above z = 0.5 and at a sixteenth of that
    // elsewhere, and 20 strays 0.15 outside its sparse part: next to the dense cap the plane of the densest
    // neighbours misses the sparse points by the sphere's curvature, the quadric over it does not (with the
    // plane alone, kDenseSurfaceCurvedShare 0, 15 sparse points went as sparse).
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::vector<double> xyz;
    const int lattice = 40000;
    for (int i = 0; i < lattice; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / lattice, r = std::sqrt(1.0 - z * z);
        const double phi = M_PI * (1.0 + std::sqrt(5.0)) * (i + 0.5);
        if (z > 0.5 || uniform(rng) < 1.0 / 16) pco_test::append(xyz, r * std::cos(phi), r * std::sin(phi), z);
    }
    const std::size_t surface = xyz.size() / 3;
    for (int i = 0; i < 20; ++i) {
        const double z = 0.1 + 0.02 * i, phi = 0.7 * i, r = std::sqrt(1.0 - z * z);
        pco_test::append(xyz, 1.15 * r * std::cos(phi), 1.15 * r * std::sin(phi), 1.15 * z);
    }
    DensityResult result;
    const auto reasons = defaultReasons(xyz, result);
    int sparse_surface = 0, strays_removed = 0;
    for (std::size_t i = 0; i < surface; ++i) sparse_surface += reasons[i] == OutlierReason::Sparse;
    for (std::size_t i = surface; i < xyz.size() / 3; ++i) strays_removed += reasons[i] != OutlierReason::Kept;
    EXPECT_EQ(sparse_surface, 0);
    EXPECT_EQ(strays_removed, 20);
}

TEST(LocalDensity, ALonePointOfARandomSamplingStaysAndALoneStrayAboveItGoes) {
    // 20 000 points drawn at random on a unit square (noise 0.001 across it) and 20 strays 1.5–2.5 spacings
    // above it: a few surface points are none of their neighbours' nearest and the graph links them to nothing
    // (without the sheet test 5 went, 4 of them as small groups); they lie on the sheet of their dense
    // neighbours, the strays off it.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::normal_distribution<double> noise(0.0, 0.001);
    std::vector<double> xyz;
    for (int i = 0; i < 20000; ++i) pco_test::append(xyz, uniform(rng), uniform(rng), noise(rng));
    const std::size_t surface = xyz.size() / 3;
    for (int i = 0; i < 20; ++i)
        pco_test::append(xyz, 0.1 + 0.8 * uniform(rng), 0.1 + 0.8 * uniform(rng), 0.012 + 0.006 * uniform(rng));
    DensityResult result;
    const auto reasons = defaultReasons(xyz, result);
    int surface_removed = 0, strays_removed = 0;
    for (std::size_t i = 0; i < surface; ++i) surface_removed += reasons[i] != OutlierReason::Kept;
    for (std::size_t i = surface; i < xyz.size() / 3; ++i) strays_removed += reasons[i] != OutlierReason::Kept;
    for (std::size_t i = 0; i < surface; ++i) EXPECT_NE(reasons[i], OutlierReason::SmallGroup) << i;
    EXPECT_LE(surface_removed, 1);  // one in a void wide enough for its density to remove it
    EXPECT_GE(strays_removed, 17);
}

TEST(LocalDensity, WithAViewpointVeilPointsGoAndGrazingSurfacesStay) {
    const double step = pco_test::kStationStep;
    std::vector<double> is_veil;  // 1 for the mixed pixels
    const std::vector<double> xyz = pco_test::stationScan({0.0, 0.0, 0.0}, &is_veil);
    DensityParams params;
    params.use_viewpoint = true;
    const DensityResult result = localDensity(view(xyz), params);
    EXPECT_NEAR(result.angular_step, step, 0.5 * step);
    const auto reasons = outlierReasons(result, automaticThreshold(result.probability, params.density_scale));
    int veil_found = 0, veil_total = 0, surface_removed = 0, by_veil_test = 0;
    for (std::size_t i = 0; i < reasons.size(); ++i) {
        if (is_veil[i] > 0) {
            ++veil_total;
            veil_found += reasons[i] != OutlierReason::Kept;
            by_veil_test += reasons[i] == OutlierReason::Veil;
        } else {
            surface_removed += reasons[i] != OutlierReason::Kept;
        }
    }
    EXPECT_EQ(veil_total, 20);
    EXPECT_EQ(veil_found, veil_total);
    EXPECT_EQ(surface_removed, 0);
    EXPECT_GT(by_veil_test, 0);  // some are found by the viewpoint alone
    DensityParams without_viewpoint;
    without_viewpoint.estimate_viewpoint = false;
    EXPECT_TRUE(localDensity(view(xyz), without_viewpoint).veil.empty());
    params.viewpoint = {0.0, std::nan(""), 0.0};
    EXPECT_THROW(localDensity(view(xyz), params), std::invalid_argument);
}

TEST(LocalDensity, AVeilAlongTheLineOfSightGoesFromFewerSteps) {
    // Rays 0.004 rad apart onto a wall 10 away, half the view blocked by a plate 6 away; along the depth
    // edge 80 % of the pixels are mixed, at random ranges between: a sheet containing the lines of sight.
    std::vector<double> xyz;
    std::vector<std::uint8_t> mixed;
    appendDepthEdge(xyz, mixed, 23, 50, 50);
    DensityParams params;
    params.use_viewpoint = true;
    const DensityResult result = localDensity(view(xyz), params);
    std::size_t veil_mixed = 0, mixed_total = 0, veil_surface = 0;
    for (std::size_t i = 0; i < mixed.size(); ++i) {
        mixed_total += mixed[i];
        (mixed[i] ? veil_mixed : veil_surface) += result.veil[i];
    }
    EXPECT_EQ(veil_surface, 0u) << "the plate, its edge and the wall stay";
    // 58 of these 60; the 3-step test alone finds 52.
    EXPECT_GE(veil_mixed, mixed_total * 19 / 20) << veil_mixed << " of " << mixed_total;
}

TEST(LocalDensity, APointNoAdjacentRayContinuesIsAVeilPointAndADashedBarIsNot) {
    // The scene above with mixed pixels on two columns at the depth edge, so that a mixed pixel's nearest
    // neighbours are often mixed pixels a few rows away at about its range, and a bar 4 away hit on every
    // other row, whose nearest neighbours, two steps away, do not continue it either.
    std::vector<double> xyz;
    std::vector<std::uint8_t> kind;  // 0 surface, 1 mixed, 2 bar
    appendDepthEdge(xyz, kind, 29, 49, 50);
    for (int row = -12; row < 12; ++row) {
        pco_test::append(xyz, 4.0, 0.4, 4.0 * std::tan(0.008 * row));
        kind.push_back(2);
    }
    const VeilByKind veil = veilByKind(xyz, kind);
    EXPECT_EQ(veil.found[0], 0u) << "the plate, its edge and the wall stay";
    EXPECT_EQ(veil.found[2], 0u) << "the bar stays";
    // Fails without the rule.
    EXPECT_GE(veil.found[1], veil.total[1] * 9 / 10) << veil.found[1] << " of " << veil.total[1];
}

TEST(LocalDensity, AMixedPixelNoAdjacentRayContinuesIsAVeilPointAmongOthers) {
    // The scene above with mixed pixels on three columns at the depth edge (80 % of its pixels): a mixed
    // pixel's nearest neighbours in space are mixed pixels on nearby rays, some at about its range, which
    // continue it; its adjacent rays hit the plate, the wall or mixed pixels at other ranges.
    std::vector<double> xyz;
    std::vector<std::uint8_t> mixed;
    appendDepthEdge(xyz, mixed, 31, 49, 51);
    DensityParams params;
    params.use_viewpoint = true;
    const DensityResult result = localDensity(view(xyz), params);
    std::size_t veil_mixed = 0, mixed_total = 0, veil_surface = 0;
    for (std::size_t i = 0; i < mixed.size(); ++i) {
        mixed_total += mixed[i];
        (mixed[i] ? veil_mixed : veil_surface) += result.veil[i];
    }
    EXPECT_EQ(veil_surface, 0u) << "the plate, its edge and the wall stay";
    // 157 of these 182; without the nearest rays' test (kVeilRay…) 141.
    EXPECT_GE(veil_mixed, mixed_total * 4 / 5) << veil_mixed << " of " << mixed_total;
}

TEST(LocalDensity, TwoMixedPixelsThatContinueOnlyEachOtherAreVeilPoints) {
    // The depth edge's geometry without its mixed pixels, and on the wall's last column (49) lone pairs of mixed
    // pixels: two adjacent rows at one range, every third row, each pair 8 cm (about 2.5 steps) farther than the
    // one below, so that a pair's nearest neighbours in space lie at about its range while its adjacent rays hit
    // the plate, the wall or the other. And a bar 4 away hit on two rows of every four: lone pairs too, but at the
    // range of their neighbours along it.
    std::vector<double> xyz;
    std::vector<std::uint8_t> paired;  // 0 surface, 1 mixed, 2 bar
    appendDepthEdge(xyz, paired, 7, 1, 0);  // no mixed pixels
    for (int row = -12; row < 12; ++row)
        if ((row + 12) % 4 < 2) {
            pco_test::append(xyz, 4.0, 0.4, 4.0 * std::tan(0.004 * row));
            paired.push_back(2);
        }
    std::mt19937 rng(8);
    std::normal_distribution<double> noise(0.0, 0.002);
    for (int row = 0; row + 1 < 75; row += 3)
        for (int member = 0; member < 2; ++member) {
            const std::size_t i = static_cast<std::size_t>(row + member) * 100 + 49;
            const double az = 0.004 * (49 - 50), el = 0.004 * (row + member - 37);
            const double dx = std::cos(el) * std::cos(az), dy = std::cos(el) * std::sin(az), dz = std::sin(el);
            const double t = (6.6 + 0.08 * (row / 3)) / dx + noise(rng);
            xyz[3 * i] = t * dx;
            xyz[3 * i + 1] = t * dy;
            xyz[3 * i + 2] = t * dz;
            paired[i] = 1;
        }
    const VeilByKind veil = veilByKind(xyz, paired);
    EXPECT_EQ(veil.found[0], 0u) << "the plate, its edge and the wall stay";
    EXPECT_EQ(veil.found[2], 0u) << "the bar stays";
    // 0 of the 50 when a lone pair's continuation counts.
    EXPECT_GE(veil.found[1], veil.total[1] * 9 / 10) << veil.found[1] << " of " << veil.total[1];
}

TEST(LocalDensity, IsolatedClusterIsFlaggedWithTheNeighborhoodScale) {
    auto xyz = pco_test::noisySphere(3000, 0.002, 4);
    for (int i = 0; i < 8; ++i) pco_test::append(xyz, 0.003 * i, 0.0, 1.5);  // a tight blob above the pole
    // With the paper's k = 50 the 7 close mates weigh 7/50 in LD; a cluster near k/2 points would not be caught.
    const auto pro = localDensity(view(xyz), withScale(DensityScale::Neighborhood)).probability;
    const auto mask = outlierMask({pro, {}}, automaticThreshold(pro, DensityScale::Neighborhood));
    for (std::size_t i = 3000; i < 3008; ++i) EXPECT_TRUE(mask[i]) << i << " pro " << pro[i];
    EXPECT_LE(flagged(mask).size(), 3008u * 0.01 + 8);
}

TEST(LocalDensity, LiteralReadingIsScaleFreeAndBounded) {
    const auto xyz = sphereWithFarPoints();
    DensityParams params;
    params.density_scale = DensityScale::Point;
    const auto pro = localDensity(view(xyz), params).probability;
    for (double p : pro) {
        EXPECT_GE(p, 0.0);
        EXPECT_LE(p, 1.0 - std::exp(-1.0) + 1e-12);
    }
    std::vector<double> scaled(xyz);
    for (double& c : scaled) c *= 1000.0;
    const auto pro_scaled = localDensity(view(scaled), params).probability;
    for (std::size_t i = 0; i < pro.size(); ++i) EXPECT_NEAR(pro[i], pro_scaled[i], 1e-12);
}

TEST(LocalDensity, EquidistantNeighboursGiveOneMinusInverseE) {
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
    EXPECT_NEAR(localDensity(view(xyz), params).probability[0], 1.0 - std::exp(-1.0), 1e-15);
}

TEST(LocalDensity, DuplicateStacksAreDensestNotUndefined) {
    std::vector<double> xyz;
    for (int i = 0; i < 30; ++i) pco_test::append(xyz, 1, 1, 1);
    for (DensityScale scale : kAllScales) {
        DensityParams params;
        params.k_neighbors = 10;
        params.density_scale = scale;
        for (double p : localDensity(view(xyz), params).probability) EXPECT_EQ(p, 0.0);
    }
}

TEST(LocalDensity, ResultDoesNotDependOnThreadCount) {
    const auto xyz = sphereWithFarPoints();
    for (DensityScale scale : kAllScales) {
        DensityParams one, many;
        one.density_scale = many.density_scale = scale;
        one.num_threads = 1;
        many.num_threads = 4;
        const auto a = localDensity(view(xyz), one), b = localDensity(view(xyz), many);
        EXPECT_EQ(a.probability, b.probability);
        EXPECT_EQ(a.detached, b.detached);
    }
}

TEST(LocalDensity, EmptyCloudGivesEmptyResult) {
    EXPECT_TRUE(localDensity(PointsView{}, DensityParams{}).probability.empty());
}

TEST(LocalDensity, RejectsBadK) {
    const auto xyz = pco_test::noisyPlane(20, 0.01, 5);
    for (int k : {0, -3, 20, 1000}) {
        DensityParams params;
        params.k_neighbors = k;
        EXPECT_THROW(localDensity(view(xyz), params).probability, std::invalid_argument) << k;
    }
    DensityParams params;
    params.k_neighbors = 19;
    EXPECT_EQ(localDensity(view(xyz), params).probability.size(), 20u);
}

TEST(LocalDensity, RejectsNonFinitePoints) {
    auto xyz = pco_test::noisyPlane(100, 0.01, 6);
    xyz[30] = std::numeric_limits<double>::quiet_NaN();
    DensityParams params;
    params.k_neighbors = 10;
    EXPECT_THROW(localDensity(view(xyz), params).probability, std::invalid_argument);
}

TEST(LocalDensity, ProgressCanCancel) {
    const auto xyz = sphereWithFarPoints();
    int calls = 0;
    const ProgressFn stop_at_ten = [&](int percent) { ++calls; return percent < 10; };
    EXPECT_THROW(localDensity(view(xyz), DensityParams{}, stop_at_ten), Cancelled);
    EXPECT_GT(calls, 0);
    EXPECT_LE(calls, 101);
}

TEST(LocalDensity, ProgressRisesFromZeroBeforeTheIndexToHundred) {
    const auto xyz = pco_test::noisySphere(20000, 0.002, 21);
    std::vector<int> seen;
    localDensity(view(xyz), DensityParams{}, [&](int percent) {
        seen.push_back(percent);
        return true;
    });
    ASSERT_GE(seen.size(), 20u);
    EXPECT_EQ(seen.front(), 0);  // before the kd-tree, which takes a while on large clouds
    EXPECT_EQ(seen.back(), 100);
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
}

TEST(AutomaticThreshold, IsRobustToTheOutliersThemselves) {
    std::vector<double> pro(1000, 0.6);
    for (int i = 0; i < 1000; ++i) pro[i] += 0.001 * (i % 10);
    const double clean = automaticThreshold(pro, DensityScale::Neighborhood);
    for (int i = 0; i < 50; ++i) pro.push_back(0.99);
    EXPECT_NEAR(automaticThreshold(pro, DensityScale::Neighborhood), clean, 0.005);
    EXPECT_GT(clean, 0.609);
    EXPECT_LT(clean, 0.99);
    EXPECT_EQ(automaticThreshold({}, DensityScale::Global), 1.0);
}

TEST(AutomaticThreshold, SurroundingsUseOneThresholdForEveryCloud) {
    const double expected = 1.0 - std::exp(-kSurroundingsRatio);
    EXPECT_EQ(automaticThreshold({}, DensityScale::Surroundings), expected);
    EXPECT_EQ(automaticThreshold(std::vector<double>(100, 0.3), DensityScale::Surroundings), expected);
}

TEST(OutlierReasons, SparseWinsOverSmallGroup) {
    const DensityResult result{{0.1, 0.5, 0.7, 0.1}, {0, 0, 1, 1}};
    EXPECT_EQ(outlierReasons(result, 0.5), (std::vector<OutlierReason>{OutlierReason::Kept, OutlierReason::Sparse,
                                                                      OutlierReason::Sparse, OutlierReason::SmallGroup}));
}

TEST(OutlierScore, IsProAndOneForPointsRemovedForAnotherReason) {
    const DensityResult result{{0.1, 0.5, 0.7, 0.1, 0.2}, {0, 0, 1, 1, 0}};
    const std::vector<OutlierReason> reasons{OutlierReason::Kept, OutlierReason::Sparse, OutlierReason::Sparse,
                                             OutlierReason::SmallGroup, OutlierReason::Veil};
    EXPECT_EQ(outlierScore(result, reasons), (std::vector<double>{0.1, 0.5, 0.7, 1.0, 1.0}));
}

TEST(OutlierMask, FlagsAtOrAboveThresholdOrDetached) {
    const DensityResult result{{0.1, 0.5, 0.7, 0.1}, {0, 0, 1, 1}};
    EXPECT_EQ(outlierMask(result, 0.5), (std::vector<std::uint8_t>{0, 1, 1, 1}));
}

TEST(DetachedComponents, ClusterOfHalfKAndLonePointAreDetached) {
    // 25 points in a blob is k/2 at k = 50: LD cannot flag it, the graph can.
    auto xyz = pco_test::noisySphere(4000, 0.002, 12);
    std::mt19937 rng(13);
    std::normal_distribution<double> g(0.0, 0.01);
    for (int i = 0; i < 25; ++i) pco_test::append(xyz, g(rng), g(rng), 1.6 + g(rng));
    pco_test::append(xyz, 0.0, 0.0, -1.7);  // a lone point
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    const auto& result = selection.density;
    EXPECT_EQ(std::count(result.detached.begin(), result.detached.begin() + 4000, 1), 0);
    EXPECT_EQ(std::count(result.detached.begin() + 4000, result.detached.begin() + 4025, 1), 25);
    // The lone point's density removes it: the graph links it to none and leaves it to that.
    EXPECT_EQ(result.detached.back(), 0);
    EXPECT_EQ(selection.reasons.back(), OutlierReason::Sparse);
    DensityParams off;
    off.min_component_size = 0;
    const auto without = localDensity(view(xyz), off);
    EXPECT_EQ(std::count(without.detached.begin(), without.detached.end(), 1), 0);
}

TEST(DetachedComponents, StraysAndBlobsAroundASurfaceDoNotLinkIntoAKeptPart) {
    // Uniform strays around a sphere, and blobs of 5 to 8 points among them: strays link to one another into a
    // part larger than min_component_size, and the blobs and pairs of strays that their density keeps joined it
    // and stayed when every point linked. Links join points their density keeps only.
    auto xyz = pco_test::noisySphere(4000, 0.002, 12);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    std::uniform_int_distribution<int> blob_size(5, 8);
    std::normal_distribution<double> g(0.0, 0.01);
    int strays = 0;
    while (xyz.size() < 3 * 4700) {
        const double x = u(rng), y = u(rng), z = u(rng), r = std::sqrt(x * x + y * y + z * z);
        if (std::abs(r - 1.0) < 0.25) continue;
        if (++strays % 40 == 0)
            for (int i = blob_size(rng); i > 0; --i) pco_test::append(xyz, x + g(rng), y + g(rng), z + g(rng));
        else
            pco_test::append(xyz, x, y, z);
    }
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_EQ(std::count(selection.reasons.begin(), selection.reasons.begin() + 4000, OutlierReason::Kept), 4000);
    // 125 of the 700 stayed with links between all points.
    EXPECT_LE(std::count(selection.reasons.begin() + 4000, selection.reasons.end(), OutlierReason::Kept), 90);
}

TEST(DetachedComponents, LeavesOfACanopyInGroupsOfAFewStay) {
    // A canopy: 800 leaves of 1 to 3 returns each (0.01 across), uniform in a ball 1 wide; a leaf's returns are
    // one another's nearest, so the graph links many leaves to nothing, yet each lies inside the volume of the
    // others, as near to them as they lie to one another.
    std::vector<double> xyz;
    std::mt19937 rng(8);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_int_distribution<int> returns(1, 3);
    std::normal_distribution<double> g(0.0, 0.005);
    while (xyz.size() < 3 * 2000) {
        const double x = u(rng), y = u(rng), z = u(rng);
        if (x * x + y * y + z * z > 1.0) continue;
        for (int i = returns(rng); i > 0; --i) pco_test::append(xyz, x + g(rng), y + g(rng), z + g(rng));
    }
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    const auto inner = std::count(selection.reasons.begin(), selection.reasons.end(), OutlierReason::SmallGroup);
    // 22 went without the volume test for groups of a few (7 here: outermost leaves lie outside the others).
    EXPECT_LE(inner, 10) << "small groups removed from the canopy";
}

TEST(DetachedComponents, SmallGroupsOnALineOrASheetAreKept) {
    // A scan row seen at a grazing angle and a far object's few points: small, apart, but no blob.
    auto xyz = pco_test::noisySphere(4000, 0.002, 14);
    for (int i = 0; i < 20; ++i) pco_test::append(xyz, 0.05 * i, 0.0, 2.0);              // a row
    for (int i = 0; i < 20; ++i) pco_test::append(xyz, 3.0 + 0.1 * (i % 5), 0.1 * (i / 5), 0.0);  // a sheet
    const auto result = localDensity(view(xyz), DensityParams{});
    EXPECT_EQ(std::count(result.detached.begin(), result.detached.end(), 1), 0);
}

TEST(DetachedComponents, AFewPointsFlatByChanceAreABlobAndAFewPointsOfASheetAreNot) {
    // Two boxes' corners 0.01 across, far from the sphere: 0.003 deep (surface variation 0.043, flat below
    // kMinGroupScatter but not below what 8 random points reach 1 time in 20) and 0.0002 deep (a sheet).
    auto xyz = pco_test::noisySphere(4000, 0.002, 14);
    for (double depth : {0.003, 0.0002})
        for (int corner = 0; corner < 8; ++corner)
            pco_test::append(xyz, 0.01 * (corner & 1), 0.01 * ((corner >> 1) & 1),
                             (depth > 0.001 ? 1.6 : -1.7) + depth * (corner >> 2));
    const auto result = localDensity(view(xyz), DensityParams{});
    EXPECT_EQ(std::count(result.detached.begin(), result.detached.begin() + 4000, 1), 0);
    EXPECT_EQ(std::count(result.detached.begin() + 4000, result.detached.begin() + 4008, 1), 8);
    EXPECT_EQ(std::count(result.detached.begin() + 4008, result.detached.end(), 1), 0);
}

TEST(DetachedComponents, SmallGroupsNearAKeptPartStay) {
    // Crowns over the ground seen from the air: apart, filling a volume, a few spacings off a kept part.
    auto xyz = pco_test::groundWithCrowns();
    const auto detached = localDensity(view(xyz), DensityParams{}).detached;
    EXPECT_EQ(std::count(detached.begin(), detached.begin() + 1650, 1), 0);
    EXPECT_EQ(std::count(detached.begin() + 1650, detached.end(), 1), 25) << "the blob in the air goes";
    // Only what the δ keeps is a part to attach to: at 0.5 every ground point is sparse, and the crowns go (as
    // small groups where their density keeps them).
    const Stage1Selection strict = selectOutliers(view(xyz), DensityParams{}, 0.5);
    EXPECT_EQ(std::count(strict.reasons.begin() + 1600, strict.reasons.end(), OutlierReason::Kept), 0);
    // The second crown stays through the first only.
    xyz.erase(xyz.begin() + 3 * 1600, xyz.begin() + 3 * 1625);
    const auto alone = localDensity(view(xyz), DensityParams{}).detached;
    EXPECT_EQ(std::count(alone.begin() + 1600, alone.begin() + 1625, 1), 25);
}

TEST(DetachedComponents, AGroupAttachesToASparserPartOfAtLeastMinComponentSizePoints) {
    // A far object over its ground's last scan row, much sparser than the object (street coarse 15's bunny at
    // 55 m went so): the row's 80 points are a part kept anyway, and the object attaches to it.
    auto xyz = pco_test::crownOverASparseRow();
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_EQ(std::count(selection.reasons.begin() + 1680, selection.reasons.end(), OutlierReason::Kept), 25);
    // Without the row, nothing holds the object.
    xyz.erase(xyz.begin() + 3 * 1600, xyz.begin() + 3 * 1680);
    const Stage1Selection alone = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_EQ(std::count(alone.reasons.begin() + 1600, alone.reasons.end(), OutlierReason::SmallGroup), 25);
}

TEST(DetachedComponents, APairAFewSpacingsOffAKeptPartAttachesAndAPairInTheAirGoes) {
    // Two points 0.05 apart, 0.25 over a ground sampled 0.1 apart (as the tip of a far object's ear, a scan row
    // apart from the rest of it), and the same pair 2 up: each pair is its own group, dense for its density.
    std::vector<double> xyz;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) pco_test::append(xyz, 0.1 * i, 0.1 * j, 0.0);
    for (const double height : {0.25, 2.0}) {
        pco_test::append(xyz, 2.02, 2.03, height);
        pco_test::append(xyz, 2.07, 2.03, height);
    }
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_EQ(std::count(selection.reasons.begin(), selection.reasons.begin() + 1602, OutlierReason::Kept), 1602);
    EXPECT_EQ(selection.reasons[1602], OutlierReason::SmallGroup);
    EXPECT_EQ(selection.reasons[1603], OutlierReason::SmallGroup);
}

TEST(DetachedComponents, AGroupAttachesPastTheStraysBetweenItAndTheGround) {
    // Three lone strays around the first crown's foot, each crown point's nearest outside point (as the mixed
    // pixels between a crown's edge and the ground seen from the air): the crown still attaches, past them
    // (with only the nearest outside point judged it went whole), and they go.
    auto xyz = pco_test::groundWithCrowns();
    xyz.erase(xyz.begin() + 3 * 1625, xyz.end());  // the ground and the first crown
    for (int a = 0; a < 3; ++a) {
        const double angle = a * 2 * 3.14159265358979 / 3;
        pco_test::append(xyz, 1.0 + 0.3 * std::cos(angle), 1.0 + 0.3 * std::sin(angle), 0.22);
    }
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_EQ(std::count(selection.density.detached.begin() + 1600, selection.density.detached.begin() + 1625, 1), 0);
    EXPECT_EQ(std::count(selection.reasons.begin() + 1625, selection.reasons.end(), OutlierReason::Kept), 0);
}

TEST(DetachedComponents, AllIdenticalPointsAreOneComponentNotDetached) {
    std::vector<double> xyz;
    for (int i = 0; i < 30; ++i) pco_test::append(xyz, 1, 1, 1);
    DensityParams params;
    params.k_neighbors = 10;
    const auto result = localDensity(view(xyz), params);
    const auto mask = outlierMask(result, automaticThreshold(result.probability, params.density_scale));
    EXPECT_EQ(std::count(mask.begin(), mask.end(), 1), 0);
}

TEST(DetachedComponents, AmongEquallyLargeComponentsTheFirstInInputOrderIsTheLargest) {
    // Two jittered 3x3x3 cubes of points and nothing else: the one that counts as the largest is
    // kept, the other detached, and which is which must follow the caller's order, not the index's.
    std::mt19937 rng(17);
    std::normal_distribution<double> g(0.0, 0.0005);
    std::vector<double> first, second;
    for (int i = 0; i < 27; ++i) {
        pco_test::append(first, 0.01 * (i % 3) + g(rng), 0.01 * (i / 3 % 3) + g(rng), 0.01 * (i / 9) + g(rng));
        pco_test::append(second, 5 + 0.01 * (i % 3) + g(rng), 0.01 * (i / 3 % 3) + g(rng), 0.01 * (i / 9) + g(rng));
    }
    DensityParams params;
    params.k_neighbors = 10;
    for (bool swap : {false, true}) {
        std::vector<double> xyz = swap ? second : first;
        const std::vector<double>& rest = swap ? first : second;
        xyz.insert(xyz.end(), rest.begin(), rest.end());
        const auto detached = localDensity(view(xyz), params).detached;
        EXPECT_EQ(std::count(detached.begin(), detached.begin() + 27, 1), 0);
        EXPECT_EQ(std::count(detached.begin() + 27, detached.end(), 1), 27);
    }
}

TEST(DetachedComponents, RejectsNegativeMinimumSize) {
    const auto xyz = pco_test::noisyPlane(20, 0.01, 16);
    DensityParams params;
    params.k_neighbors = 5;
    params.min_component_size = -1;
    EXPECT_THROW(localDensity(view(xyz), params), std::invalid_argument);
}

TEST(LocalDensity, ADashedWireStaysToItsEndsThoughItsDensityAloneWouldRemoveIt) {
    // The dashed wire over its plane, and a lone stray at the wire's height off its line.
    std::mt19937 rng(5);
    std::vector<double> xyz = dashedWireOverAPlane(rng);
    const std::size_t stray = xyz.size() / 3, wire_begin = stray - 12;
    pco_test::append(xyz, 0.4, 0.1, 0.3);
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    int sparse_by_density = 0;
    for (std::size_t i = wire_begin; i < stray; ++i) {
        sparse_by_density += selection.density.probability[i] >= selection.threshold;
        // Two of its points or more on each side (kLineSideMembers), or, for the last two at each end, on the
        // line of a neighbour that has them.
        EXPECT_EQ(selection.reasons[i], OutlierReason::Kept) << i - wire_begin;
    }
    EXPECT_EQ(sparse_by_density, 12) << "the wire is sparse for the plane under it";
    EXPECT_EQ(selection.reasons[stray], OutlierReason::Sparse);
    EXPECT_EQ(selection.density.structure[stray], 0);
}

TEST(LocalDensity, AWiresLastPointStaysWhereAPostCrowdsItsLineOutOfItsNearest) {
    // The dashed wire over its plane, and a short post of 10 points just past its last point and beside it, nearer to
    // that point than the wire's third from last: the last point's kLineNeighbors nearest hold one wire point only.
    std::mt19937 rng(5);
    std::vector<double> xyz = dashedWireOverAPlane(rng);
    const std::size_t last = xyz.size() / 3 - 1, wire_begin = last - 11;
    const double end_x = xyz[3 * last], end_y = xyz[3 * last + 1], end_z = xyz[3 * last + 2];
    for (int d = 0; d < 10; ++d) pco_test::append(xyz, end_x + 0.09, end_y + 0.05, end_z + 0.01 * (d - 4.5));
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_GE(selection.density.probability[last], selection.threshold) << "sparse for the plane under it";
    for (std::size_t i = wire_begin; i <= last; ++i)
        EXPECT_EQ(selection.reasons[i], OutlierReason::Kept) << i - wire_begin;
}

TEST(LocalDensity, WithAViewpointACanopysLeavesStay) {
    // A station 0.2° apart in azimuth and elevation: a wall 15 ahead, and before it a crown of 3000 small
    // leaves (discs of radius 0.04, randomly turned) filling a ball of radius 1 at 10: a volume, some of
    // whose leaves, seen edge-on or alone between others at other ranges, the range test reads as veil points.
    const double step = pco_test::kStationStep;
    std::mt19937 rng(11);
    const std::vector<Leaf> leaves = crownOfLeaves(rng, 3000, Eigen::Vector3d(10.0, 0.0, 0.0));
    std::vector<double> xyz;
    std::vector<std::uint8_t> on_leaf;
    for (int i = -60; i <= 60; ++i)
        for (int j = -40; j <= 40; ++j) {
            const double az = i * step, el = j * step;
            const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
            double t = 15.0 / d.x();
            const bool leaf_hit = nearerLeaf(leaves, 0.04, d, t);
            pco_test::append(xyz, t * d.x(), t * d.y(), t * d.z());
            on_leaf.push_back(leaf_hit);
        }
    DensityParams params;
    params.use_viewpoint = true;
    const Stage1Selection selection = selectOutliers(view(xyz), params, 0.0);
    std::size_t leaf_points = 0, leaf_removed = 0, leaf_veil = 0, leaf_veil_kept = 0, wall_removed = 0;
    for (std::size_t i = 0; i < on_leaf.size(); ++i) {
        const bool removed = selection.reasons[i] != OutlierReason::Kept;
        if (!on_leaf[i]) {
            wall_removed += removed;
            continue;
        }
        ++leaf_points;
        leaf_removed += removed;
        const bool veil_dense = selection.density.veil[i] && selection.density.probability[i] < selection.threshold;
        leaf_veil += veil_dense;
        leaf_veil_kept += veil_dense && !removed;
    }
    EXPECT_EQ(wall_removed, 0u);
    EXPECT_GE(leaf_veil, 20u) << "of " << leaf_points;  // 27 of 2255
    EXPECT_GE(4 * leaf_veil_kept, 3 * leaf_veil) << leaf_veil_kept << " of " << leaf_veil << " kept in the volume";
    EXPECT_LE(100 * leaf_removed, leaf_points) << leaf_removed << " of " << leaf_points;
}

/// A station's rays 0.004 rad apart onto a crown of 250 leaves (discs of radius 0.05, randomly turned) filling a ball
/// of radius 1 at 8, and a wall at 12; at depth edges (a range jump over 0.5) half the pixels mixed, at a random range
/// between the two surfaces. Each return's label: 0 leaf, 1 wall, 2 mixed pixel.
struct CrownScan {
    std::vector<double> xyz;
    std::vector<int> label;
};

CrownScan crownBeforeAWall() {
    std::mt19937 rng(31);
    const std::vector<Leaf> leaves = crownOfLeaves(rng, 250, Eigen::Vector3d(8.0, 0.0, 0.0));
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    constexpr int kSide = 100;
    std::vector<Eigen::Vector3d> rays;
    std::vector<double> range;
    CrownScan scan;
    std::vector<int>& label = scan.label;
    for (int i = 0; i < kSide; ++i)
        for (int j = 0; j < kSide; ++j) {
            const double el = -0.2 + 0.004 * i, az = -0.2 + 0.004 * j;
            const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
            double t = 12.0 / d.x();
            const int hit = nearerLeaf(leaves, 0.05, d, t) ? 0 : 1;
            rays.push_back(d);
            range.push_back(t);
            label.push_back(hit);
        }
    for (int i = 0; i < kSide; ++i)
        for (int j = 0; j < kSide; ++j) {
            const int c = i * kSide + j;
            double t = range[c];
            for (const int other : {c - kSide, c + kSide, c - 1, c + 1}) {
                if (other < 0 || other >= kSide * kSide || (other % kSide != j && other / kSide != i)) continue;
                if (std::abs(range[other] - range[c]) > 0.5 && label[c] != 2) {
                    if (u(rng) < 0.5) {
                        const double near = std::min(range[c], range[other]), far = std::max(range[c], range[other]);
                        t = near + (0.15 + 0.7 * u(rng)) * (far - near);
                        label[c] = 2;
                    }
                    break;
                }
            }
            t += 0.002 * g(rng);
            pco_test::append(scan.xyz, t * rays[c].x(), t * rays[c].y(), t * rays[c].z());
        }
    return scan;
}

TEST(LocalDensity, WithAViewpointACrownsFrontLeavesStayWhereNothingLiesBeforeThem) {
    // Leaves hit once to three times on the crown's near side are sparse for the leaves around them; nothing lies
    // before them on an adjacent ray, as the near surface does before a mixed pixel.
    const CrownScan scan = crownBeforeAWall();
    const std::vector<double>& xyz = scan.xyz;
    const std::vector<int>& label = scan.label;
    DensityParams params;
    params.use_viewpoint = true;
    const Stage1Selection selection = selectOutliers(view(xyz), params, 0.0);
    std::size_t removed[3] = {0, 0, 0}, count[3] = {0, 0, 0};
    for (std::size_t i = 0; i < label.size(); ++i) {
        ++count[label[i]];
        removed[label[i]] += selection.reasons[i] != OutlierReason::Kept;
    }
    EXPECT_EQ(removed[1], 0u) << "of the wall's " << count[1];
    EXPECT_LE(removed[0], 25u) << "of " << count[0] << " leaf returns";  // 18 of 465; 43 without the near side test
    // 288 of 807; 176 before the veil volume test (kVeilVolumeContinuedShare), 179 without the near side test then
    EXPECT_GE(removed[2], 270u) << "of " << count[2] << " mixed pixels";
}

TEST(LocalDensity, WithAViewpointTheMixedPixelsFillingTheVolumeBehindACrownAreVeilPoints) {
    // Behind the crown nearly every pixel is a depth edge: its mixed pixels fill the volume between the leaves and
    // the wall, as a canopy fills its own, and no neighbour continues them (kVeilVolumeContinuedShare); the leaves,
    // hit by several adjacent rays, continue one another.
    const CrownScan scan = crownBeforeAWall();
    DensityParams params;
    params.use_viewpoint = true;
    const Stage1Selection selection = selectOutliers(view(scan.xyz), params, 0.0);
    std::size_t behind = 0, behind_veil = 0, leaves = 0, leaves_veil = 0;
    for (std::size_t i = 0; i < scan.label.size(); ++i) {
        const double range = Eigen::Map<const Eigen::Vector3d>(&scan.xyz[3 * i]).norm();
        const bool veil = selection.reasons[i] == OutlierReason::Veil;
        if (scan.label[i] == 2 && range > 9.0) {  // beyond the crown's ball
            ++behind;
            behind_veil += veil;
        } else if (scan.label[i] == 0) {
            ++leaves;
            leaves_veil += veil;
        }
    }
    EXPECT_GE(behind_veil, 200u) << "of " << behind;   // 242 of 659; 134 without the test
    EXPECT_LE(leaves_veil, 20u) << "of " << leaves;    // 15 of 465, as without it
}

TEST(LocalDensity, StraysFarFromTheSurfaceGoWithTheirCompanyAndASurfaceAmongThemStays) {
    // A plane sampled 0.01 apart, 250 strays over a volume above it (as sparse around one another as around
    // the plane: far from it, their density alone keeps many), a blob of 12 among them and a small square patch
    // sampled as densely as the plane, 0.8 above it.
    std::mt19937 rng(11);
    std::vector<double> xyz = flatSquare(rng);
    const std::size_t strays_begin = xyz.size() / 3;
    appendStraysAbove(xyz, rng, 250, 1.2);
    const std::size_t blob_begin = xyz.size() / 3;
    std::normal_distribution<double> g(0.0, 0.004);
    for (int i = 0; i < 12; ++i) pco_test::append(xyz, 0.2 + g(rng), 0.6 + g(rng), 1.0 + g(rng));
    const std::size_t patch_begin = xyz.size() / 3;
    appendPatch(xyz, rng, 15, 15, 0.5, 0.5, 0.01, 0.0005, false);
    for (std::size_t i = patch_begin; i < xyz.size() / 3; ++i) xyz[3 * i + 2] += 0.8;
    // A far object's few points: the corner of a box, two faces of 2 × 5 points 0.02 apart (volume-like
    // around each point, flat as a group).
    const std::size_t small_begin = xyz.size() / 3;
    for (int i = 0; i < 2; ++i)
        for (int z = 0; z < 5; ++z) {
            pco_test::append(xyz, 0.1 + 0.02 * i, 0.1, 0.9 + 0.02 * z);
            pco_test::append(xyz, 0.1, 0.12 + 0.02 * i, 0.9 + 0.02 * z);
        }
    const std::size_t n = xyz.size() / 3;

    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    std::size_t strays_kept_by_density = 0, among = 0, kept_strays = 0;
    for (std::size_t i = strays_begin; i < patch_begin; ++i) {
        strays_kept_by_density += selection.density.probability[i] < selection.threshold;
        among += selection.reasons[i] == OutlierReason::AmongStrays;
        kept_strays += selection.reasons[i] == OutlierReason::Kept;
    }
    EXPECT_GT(strays_kept_by_density, 60u) << "far from the plane, the strays' density alone keeps many";
    EXPECT_GT(among, strays_kept_by_density / 2) << "most of those lie among strays";
    EXPECT_LT(kept_strays, strays_kept_by_density / 3);
    for (std::size_t i = blob_begin; i < patch_begin; ++i) EXPECT_NE(selection.reasons[i], OutlierReason::Kept) << i;
    for (std::size_t i = 0; i < strays_begin; ++i) ASSERT_EQ(selection.reasons[i], OutlierReason::Kept) << i;
    std::size_t patch_removed = 0;
    for (std::size_t i = patch_begin; i < small_begin; ++i) patch_removed += selection.reasons[i] != OutlierReason::Kept;
    std::size_t small_among = 0;
    for (std::size_t i = small_begin; i < n; ++i) small_among += selection.density.among_strays[i];
    EXPECT_EQ(small_among, 0u) << "a small group on a sheet is what a scanner sees of a far object";
    for (std::size_t i = small_begin; i < n; ++i) EXPECT_EQ(selection.reasons[i], OutlierReason::Kept) << i;
    EXPECT_LE(patch_removed, 4u) << "a flat patch among the strays has its own points around it";
    EXPECT_EQ(outlierScore(selection.density, selection.reasons)[blob_begin] == 1.0,
              selection.reasons[blob_begin] != OutlierReason::Sparse);
    // The other scales read the paper's Eq 4 alone.
    EXPECT_TRUE(localDensity(view(xyz), withScale(DensityScale::Neighborhood)).among_strays.empty());
}

TEST(LocalDensity, StraysAboveTheSurfaceGoRoundByRound) {
    // A plane sampled 0.01 apart and 300 strays spread evenly over a column 1 high above it (about 0.13 apart): their
    // density removes those within 0.3 of the plane, the first round of their company those up to 0.4, and the
    // second one stray spacing higher: of the 35 strays 0.4–0.5 above the plane, 8 go in one round, 27 in two.
    std::mt19937 rng(5);
    std::vector<double> xyz = flatSquare(rng);
    const std::size_t strays_begin = xyz.size() / 3;
    appendStraysAbove(xyz, rng, 300, 1.0);
    const std::size_t n = xyz.size() / 3;

    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    std::size_t band = 0, removed = 0, sparse = 0;
    for (std::size_t i = strays_begin; i < n; ++i) {
        if (xyz[3 * i + 2] < 0.4 || xyz[3 * i + 2] >= 0.5) continue;
        ++band;
        removed += selection.reasons[i] != OutlierReason::Kept;
        sparse += selection.reasons[i] == OutlierReason::Sparse;
    }
    EXPECT_GT(band, 20u);
    EXPECT_EQ(sparse, 0u) << "0.4 above the plane the strays' density keeps them";
    EXPECT_GE(10 * removed, 6 * band) << removed << " of the " << band << " strays 0.4–0.5 above the plane";
    for (std::size_t i = 0; i < strays_begin; ++i) ASSERT_EQ(selection.reasons[i], OutlierReason::Kept) << i;
}

TEST(LocalDensity, LonePointsInsideAVolumeOfKeptPointsStayAndDustInFrontOfASurfaceGoes) {
    // A canopy of 2000 leaves (clusters of 4 points 0.004 apart) filling a ball of radius 1, a leaf hit only
    // once at 40 random places well inside it (sparse for the leaves' sampling), and a plane sampled 0.02 apart
    // beside it with 20 dust returns 0.3 in front of it.
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto inBall = [&](double radius) {
        Eigen::Vector3d v(g(rng), g(rng), g(rng));
        return Eigen::Vector3d(v.normalized() * radius * std::cbrt(u(rng)));
    };
    std::vector<double> xyz;
    std::vector<std::uint8_t> deep;  // a leaf's point within 0.7 of the centre
    for (int leaf = 0; leaf < 2000; ++leaf) {
        const Eigen::Vector3d c = inBall(1.0);
        for (int p = 0; p < 4; ++p) {
            pco_test::append(xyz, c.x() + 0.004 * g(rng), c.y() + 0.004 * g(rng), c.z() + 0.004 * g(rng));
            deep.push_back(c.norm() < 0.7);
        }
    }
    const std::size_t lone_begin = xyz.size() / 3;
    for (int i = 0; i < 40; ++i) {
        const Eigen::Vector3d c = inBall(0.6);
        pco_test::append(xyz, c.x(), c.y(), c.z());
    }
    const std::size_t plane_begin = xyz.size() / 3;
    for (int i = 0; i < 60; ++i)
        for (int j = 0; j < 60; ++j) pco_test::append(xyz, 3.0 + 0.02 * i, 0.02 * j, 0.0);
    const std::size_t dust_begin = xyz.size() / 3;
    for (int i = 0; i < 20; ++i) pco_test::append(xyz, 3.1 + u(rng), 0.1 + u(rng), 0.3);
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    std::size_t lone_sparse = 0, lone_removed = 0, deep_leaf = 0, deep_removed = 0, plane_removed = 0,
                dust_sparse = 0, dust_sparse_removed = 0;
    for (std::size_t i = 0; i < selection.reasons.size(); ++i) {
        const bool removed = selection.reasons[i] != OutlierReason::Kept;
        if (i < lone_begin) {
            deep_leaf += deep[i];
            deep_removed += deep[i] && removed;
        } else if (i < plane_begin) {
            lone_removed += removed;
            lone_sparse += selection.density.probability[i] >= selection.threshold;
        } else if (i < dust_begin) {
            plane_removed += removed;
        } else if (selection.density.probability[i] >= selection.threshold) {
            ++dust_sparse;
            dust_sparse_removed += removed;
        }
    }
    EXPECT_GE(lone_sparse, 30u) << "their density alone removes them";
    EXPECT_LE(2 * lone_removed, 40u) << "most stay";
    EXPECT_LE(50 * deep_removed, deep_leaf) << "the leaves inside the crown stay, though the links split them off";
    EXPECT_EQ(plane_removed, 0u);
    EXPECT_GE(dust_sparse, 10u);
    EXPECT_EQ(dust_sparse_removed, dust_sparse) << "no volume keeps dust in front of a surface";
}

TEST(LocalDensity, AStrayInTheCavityOfAClosedSurfaceGoes) {
    // A hollow cube of side 1, its faces sampled 0.1 apart (with a little noise), and a stray at its centre: its
    // 50 neighbours surround it on every face, as a canopy's leaves surround a leaf hit once, but it lies five
    // face spacings from them.
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.003);
    std::vector<double> xyz;
    for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side)
            for (int i = 0; i < 10; ++i)
                for (int j = 0; j < 10; ++j) {
                    double p[3];
                    p[axis] = side;
                    p[(axis + 1) % 3] = 0.05 + 0.1 * i;
                    p[(axis + 2) % 3] = 0.05 + 0.1 * j;
                    pco_test::append(xyz, p[0] + noise(rng), p[1] + noise(rng), p[2] + noise(rng));
                }
    const std::size_t stray = xyz.size() / 3;
    pco_test::append(xyz, 0.5, 0.5, 0.5);
    const Stage1Selection selection = selectOutliers(view(xyz), DensityParams{}, 0.0);
    EXPECT_EQ(selection.reasons[stray], OutlierReason::Sparse);
    EXPECT_EQ(std::count(selection.reasons.begin(), selection.reasons.end(), OutlierReason::Kept),
              static_cast<std::ptrdiff_t>(stray));
}
