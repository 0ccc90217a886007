// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "pco/plane_projection.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::view;

namespace {

/// Eq 5–7 for every point on its k = 10 neighbours, as the paper does.
PlaneParams paperProjection() {
    PlaneParams params;
    params.max_surface_variation = 1.0;
    params.plane_scales = 1;
    params.min_deviation_sigmas = 0.0;
    params.fit_quadrics = false;
    params.thin_parts = false;
    return params;
}

/// The default before quadrics: planes alone, the guard at least 0.02.
PlaneParams planesAlone() {
    PlaneParams params;
    params.fit_quadrics = false;
    params.max_surface_variation = 0.02;
    params.thin_parts = false;
    params.neighbour_surfaces = false;
    return params;
}

double rmsZ(const std::vector<double>& xyz) {
    double s = 0;
    for (std::size_t i = 2; i < xyz.size(); i += 3) s += xyz[i] * xyz[i];
    return std::sqrt(s / (xyz.size() / 3));
}

}  // namespace

TEST(PlaneProjection, PlanarInputComesBackUnchanged) {
    const auto xyz = pco_test::noisyPlane(1000, 0.0, 7);
    const auto out = projectToLocalPlanes(view(xyz), PlaneParams{}).xyz;
    ASSERT_EQ(out.size(), xyz.size());
    for (std::size_t i = 0; i < xyz.size(); ++i) EXPECT_NEAR(out[i], xyz[i], 1e-12);
}

TEST(PlaneProjection, ThePapersProjectionShrinksTheNoise) {
    // Noise a seventh of the spacing (0.014), as for a scanner: the neighbourhoods stay flat.
    const auto xyz = pco_test::noisyPlane(5000, 0.002, 8);
    const auto out = projectToLocalPlanes(view(xyz), paperProjection()).xyz;
    EXPECT_LT(rmsZ(out), 0.5 * rmsZ(xyz));
}

TEST(PlaneProjection, DefaultsMoveOnlyThePointsOffTheSurfacesNoise) {
    const auto xyz = pco_test::noisyPlane(5000, 0.002, 8);
    const Projection out = projectToLocalPlanes(view(xyz), PlaneParams{});
    // About the share of a normal distribution beyond two sigmas; each of them comes closer.
    EXPECT_GT(out.moved, xyz.size() / 3 / 50);
    EXPECT_LT(out.moved, xyz.size() / 3 / 8);
    EXPECT_LT(rmsZ(out.xyz), rmsZ(xyz));
    std::size_t farther = 0;
    for (std::size_t i = 2; i < xyz.size(); i += 3) farther += std::abs(out.xyz[i]) > std::abs(xyz[i]) + 1e-12;
    EXPECT_LT(farther, out.moved / 10);  // the plane is estimated: a few land beyond it
}

TEST(PlaneProjection, EdgeGuardKeepsAFoldSharp) {
    // Two half-planes meeting at a right angle along the y axis: z = 0 for x > 0, x = 0 for z > 0.
    std::vector<double> xyz;
    for (int i = 1; i <= 20; ++i)
        for (int j = 0; j < 20; ++j) {
            pco_test::append(xyz, 0.05 * i, 0.05 * j, 0.0);
            pco_test::append(xyz, 0.0, 0.05 * j + 0.025, 0.05 * i);
        }
    auto distanceToFold = [](const std::vector<double>& p) {  // of the points nearest the edge
        double worst = 0;
        for (std::size_t i = 0; i < p.size(); i += 3)
            if (std::min(std::abs(p[i]), std::abs(p[i + 2])) < 1e-12 && std::max(p[i], p[i + 2]) < 0.06)
                worst = std::max(worst, std::min(std::abs(p[i]), std::abs(p[i + 2])));
        return worst;
    };
    const auto rounded = projectToLocalPlanes(view(xyz), paperProjection()).xyz;
    const auto kept = projectToLocalPlanes(view(xyz), PlaneParams{}).xyz;
    std::size_t moved_unguarded = 0, moved_guarded = 0;
    for (std::size_t i = 0; i < xyz.size(); ++i) {
        moved_unguarded += std::abs(rounded[i] - xyz[i]) > 1e-9;
        moved_guarded += std::abs(kept[i] - xyz[i]) > 1e-9;
    }
    EXPECT_GT(moved_unguarded, 20u);  // without the guard the fold is rounded off
    EXPECT_EQ(moved_guarded, 0u);
    EXPECT_EQ(distanceToFold(kept), 0.0);
}

TEST(PlaneProjection, PointAboveATiltedPlaneLandsOnIt) {
    // Neighbours on the plane x + y + z = 0; the query point sits 1 unit off it along the normal.
    std::vector<double> xyz;
    const double s = 1.0 / std::sqrt(3.0);
    pco_test::append(xyz, s, s, s);
    for (int i = -2; i <= 2; ++i)
        for (int j = -2; j <= 2; ++j) pco_test::append(xyz, 0.1 * i, 0.1 * j, -0.1 * (i + j));
    PlaneParams params;
    params.k_neighbors = 25;
    const auto out = projectToLocalPlanes(view(xyz), params).xyz;
    EXPECT_NEAR(out[0], 0.0, 1e-12);
    EXPECT_NEAR(out[1], 0.0, 1e-12);
    EXPECT_NEAR(out[2], 0.0, 1e-12);
}

TEST(PlaneProjection, CollinearAndCoincidentNeighbourhoodsKeepTheirPoints) {
    std::vector<double> line, stack;
    for (int i = 0; i < 30; ++i) pco_test::append(line, 0.1 * i, 0.2 * i, 0.3 * i);
    pco_test::append(line, 0, 1, 0);
    for (int i = 0; i < 30; ++i) pco_test::append(stack, 2, 2, 2);
    pco_test::append(stack, 2, 2, 3);
    // The off-line point and every stacked point see a line or a single position: exactly unchanged.
    // Line points whose neighbourhood holds the off-line point see a plane that contains them (to the
    // closed-form eigensolver's precision).
    for (const auto* cloud : {&line, &stack}) {
        const auto out = projectToLocalPlanes(view(*cloud), PlaneParams{}).xyz;
        for (std::size_t i = 0; i < cloud->size(); ++i) EXPECT_NEAR(out[i], (*cloud)[i], 1e-8);
        for (std::size_t i = cloud->size() - 3; i < cloud->size(); ++i) EXPECT_EQ(out[i], (*cloud)[i]);
    }
    const auto stacked = projectToLocalPlanes(view(stack), PlaneParams{}).xyz;
    EXPECT_EQ(stacked, stack);
}

TEST(PlaneProjection, GeoreferencedOffsetDoesNotChangeTheResult) {
    const auto xyz = pco_test::noisyPlane(2000, 0.001, 9);
    std::vector<double> shifted(xyz);
    const double offset[3] = {4.5e5, 5.2e6, 1.2e3};
    for (std::size_t i = 0; i < shifted.size(); ++i) shifted[i] += offset[i % 3];
    const auto out = projectToLocalPlanes(view(xyz), PlaneParams{}).xyz;
    const auto out_shifted = projectToLocalPlanes(view(shifted), PlaneParams{}).xyz;
    for (std::size_t i = 0; i < out.size(); ++i) EXPECT_NEAR(out_shifted[i] - offset[i % 3], out[i], 1e-8);
}

TEST(PlaneProjection, ResultDoesNotDependOnThreadCount) {
    const auto xyz = pco_test::noisyPlane(3000, 0.002, 10);
    PlaneParams one, many;
    one.num_threads = 1;
    many.num_threads = 3;
    EXPECT_EQ(projectToLocalPlanes(view(xyz), one).xyz, projectToLocalPlanes(view(xyz), many).xyz);
}

TEST(PlaneProjection, RejectsBadK) {
    const auto xyz = pco_test::noisyPlane(10, 0.01, 11);
    for (int k : {0, 2, 10}) {
        PlaneParams params;
        params.k_neighbors = k;
        EXPECT_THROW(projectToLocalPlanes(view(xyz), params), std::invalid_argument) << k;
    }
    for (double variation : {0.0, -0.1, 1.5}) {
        PlaneParams params;
        params.k_neighbors = 5;
        params.max_surface_variation = variation;
        EXPECT_THROW(projectToLocalPlanes(view(xyz), params), std::invalid_argument) << variation;
    }
    PlaneParams no_scale, negative_deviation;
    no_scale.k_neighbors = negative_deviation.k_neighbors = 5;
    no_scale.plane_scales = 0;
    negative_deviation.min_deviation_sigmas = -1.0;
    EXPECT_THROW(projectToLocalPlanes(view(xyz), no_scale), std::invalid_argument);
    EXPECT_THROW(projectToLocalPlanes(view(xyz), negative_deviation), std::invalid_argument);
    EXPECT_TRUE(projectToLocalPlanes(PointsView{}, PlaneParams{}).xyz.empty());
}

TEST(PlaneProjection, GuardFollowsTheNoiseSoAttachedOutliersComeBack) {
    // A plane sampled on a jittered grid with noise of 0.3 spacings, and points lifted 1.5 spacings
    // (5 σ) off it: noise alone makes most neighbourhoods fail the fixed 0.02 guard.
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.3);
    std::uniform_real_distribution<double> jitter(-0.2, 0.2);
    std::vector<double> xyz;
    std::vector<std::size_t> lifted;
    for (int i = 0; i < 80; ++i)
        for (int j = 0; j < 80; ++j) {
            const bool lift = i % 9 == 4 && j % 9 == 4;
            if (lift) lifted.push_back(xyz.size() / 3);
            pco_test::append(xyz, i + jitter(rng), j + jitter(rng), lift ? 1.5 : noise(rng));
        }
    PlaneParams fixed = planesAlone();  // the guard of before, on the paper's single neighbourhood
    fixed.noise_guard_factor = 0.0;
    fixed.plane_scales = 1;
    const Projection kept_in_place = projectToLocalPlanes(view(xyz), fixed);
    const Projection adaptive = projectToLocalPlanes(view(xyz), PlaneParams{});
    EXPECT_EQ(kept_in_place.guard, static_cast<float>(0.02));  // held in single precision
    EXPECT_GT(adaptive.guard, 0.03);
    EXPECT_LT(adaptive.moved, xyz.size() / 3 / 5);  // the points within the noise stay
    double before = 0, fixed_after = 0, adaptive_after = 0;
    for (std::size_t i : lifted) {
        before += std::abs(xyz[3 * i + 2]);
        fixed_after += std::abs(kept_in_place.xyz[3 * i + 2]);
        adaptive_after += std::abs(adaptive.xyz[3 * i + 2]);
    }
    EXPECT_GT(fixed_after, 0.6 * before);     // the fixed guard leaves most lifted points where they are
    EXPECT_LT(adaptive_after, 0.3 * before);  // the defaults bring them back near the plane
}

namespace {

double norm(const double* p) { return std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]); }

/// Each point's distance to the unit sphere, over the noise.
std::vector<double> sphereDistances(const std::vector<double>& xyz, double sigma) {
    std::vector<double> d;
    for (std::size_t i = 0; i < xyz.size(); i += 3)
        d.push_back(std::abs(norm(&xyz[i]) - 1.0) / sigma);
    return d;
}

double percentile(std::vector<double> values, double share) {
    const std::size_t at = static_cast<std::size_t>(share * (values.size() - 1));
    std::nth_element(values.begin(), values.begin() + at, values.end());
    return values[at];
}

}  // namespace

TEST(PlaneProjection, QuadricsPullOutliersOntoACurvedSurfaceWithoutBendingIt) {
    // A small sphere for its sampling (spacing about 0.025, curvature bias of a 30-neighbour plane
    // several sigmas), low noise, and every 50th point pushed 8 sigmas out.
    const double sigma = 0.0005;
    auto xyz = pco_test::noisySphere(20000, sigma, 3);
    std::vector<std::size_t> pushed;
    for (std::size_t i = 0; i < xyz.size() / 3; i += 50) {
        pushed.push_back(i);
        const double r = norm(&xyz[3 * i]);
        for (int c = 0; c < 3; ++c) xyz[3 * i + c] *= (r + 8 * sigma) / r;
    }
    const PlaneParams planes = planesAlone();
    const PlaneParams quadrics;  // the default
    const std::vector<double> before = sphereDistances(xyz, sigma);
    const std::vector<double> with_planes = sphereDistances(projectToLocalPlanes(view(xyz), planes).xyz, sigma);
    const std::vector<double> with_quadrics = sphereDistances(projectToLocalPlanes(view(xyz), quadrics).xyz, sigma);
    std::vector<double> outliers_before, outliers_after;
    for (const std::size_t i : pushed) {
        outliers_before.push_back(before[i]);
        outliers_after.push_back(with_quadrics[i]);
    }
    EXPECT_LT(percentile(outliers_after, 0.5), 1.5);
    EXPECT_GT(percentile(outliers_before, 0.5), 7.5);
    std::vector<double> inliers_before, inliers_planes, inliers_quadrics;
    for (std::size_t i = 0; i < before.size(); ++i) {
        if (i % 50 == 0) continue;
        inliers_before.push_back(before[i]);
        inliers_planes.push_back(with_planes[i]);
        inliers_quadrics.push_back(with_quadrics[i]);
    }
    EXPECT_LE(percentile(inliers_quadrics, 0.9), percentile(inliers_before, 0.9));
    // Planes cut the sphere's chords: what they move lands inside it by the curvature bias.
    EXPECT_GT(percentile(inliers_planes, 0.9), percentile(inliers_quadrics, 0.9));
}

TEST(PlaneProjection, AnOutlierPushedIntoAThinPlateComesBackOntoAFace) {
    // Both faces of a plate 2.3 spacings thick, noise of 0.1 spacings; one top sample in 36, 6 apart, pushed 0.8
    // spacings into the plate. Its neighbourhood holds both faces, so its own fit fails the guard; its
    // neighbours fit their faces, and it lies off their planes.
    std::mt19937 rng(5);
    std::normal_distribution<double> noise(0.0, 0.1);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    const double thickness = 2.3;
    std::vector<double> xyz;
    std::vector<std::uint8_t> pushed;
    for (int face = 0; face < 2; ++face)
        for (int i = 0; i < 60; ++i)
            for (int j = 0; j < 60; ++j) {
                pushed.push_back(face == 1 && i % 6 == 3 && j % 6 == 3);
                pco_test::append(xyz, i + jitter(rng), j + jitter(rng),
                                 face * thickness + (pushed.back() ? -0.8 : noise(rng)));
            }
    const auto off_faces = [&](const std::vector<double>& cloud, bool of_pushed) {
        std::vector<double> off;
        for (std::size_t i = 0; i < pushed.size(); ++i)
            if (pushed[i] == of_pushed) off.push_back(std::min(std::abs(cloud[3 * i + 2]), std::abs(cloud[3 * i + 2] - thickness)));
        std::sort(off.begin(), off.end());
        return off;
    };
    PlaneParams own_only;
    own_only.thin_parts = false;
    const Projection stayed = projectToLocalPlanes(view(xyz), own_only);
    const Projection back = projectToLocalPlanes(view(xyz), PlaneParams{});
    const auto median = [](const std::vector<double>& v) { return v[v.size() / 2]; };
    const auto p90 = [](const std::vector<double>& v) { return v[v.size() * 9 / 10]; };
    EXPECT_GT(median(off_faces(stayed.xyz, true)), 0.7);  // their own fits leave them between the faces
    EXPECT_LT(median(off_faces(back.xyz, true)), 0.2);    // their neighbours' planes bring them onto one
    EXPECT_GT(back.moved, stayed.moved);
    // The faces' samples: no farther off than the noise put them.
    EXPECT_LE(p90(off_faces(back.xyz, false)), p90(off_faces(xyz, false)));
}

TEST(PlaneProjection, ThePointsOfAPlateThinnerThanItsSpacingStayOnTheirFaces) {
    // Both faces of a plate 0.65 apart, each sampled uniformly at random at a mean spacing of 1 with noise 0.07: every
    // neighbourhood holds both faces, and a point's own fit, across them, moves some points of either face towards
    // the middle.
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.07);
    std::uniform_real_distribution<double> across(0.0, 50.0);
    const double thickness = 0.65;
    std::vector<double> xyz;
    for (int face = 0; face < 2; ++face)
        for (int i = 0; i < 2500; ++i) pco_test::append(xyz, across(rng), across(rng), face * thickness + noise(rng));
    const auto movedOffTheirFace = [&](const std::vector<double>& cloud) {
        int count = 0;
        for (std::size_t i = 0; i < xyz.size() / 3; ++i) {
            const double face = i < xyz.size() / 6 ? 0.0 : thickness;
            count += std::abs(cloud[3 * i + 2] - face) > std::abs(xyz[3 * i + 2] - face) + 0.1;
        }
        return count;
    };
    PlaneParams own_fits;
    own_fits.thin_parts = false;
    EXPECT_GT(movedOffTheirFace(projectToLocalPlanes(view(xyz), own_fits).xyz), 40);  // 88 when written
    EXPECT_LT(movedOffTheirFace(projectToLocalPlanes(view(xyz), PlaneParams{}).xyz), 10);  // 2
}

TEST(PlaneProjection, AttachedOutliersAmongAThinPlatesFacesDoNotHideThem) {
    // The plate above, with 3 % of its samples pushed 5–10 σ off their face, inwards or outwards: one or two among a
    // point's neighbours tilt a face's own plane and widen its σ, so that the faces no longer look apart.
    std::mt19937 rng(5);
    const double sigma = 0.07, thickness = 0.65;
    std::normal_distribution<double> noise(0.0, sigma);
    std::uniform_real_distribution<double> across(0.0, 50.0), push(5 * sigma, 10 * sigma), unit(0.0, 1.0);
    std::vector<double> xyz;
    std::vector<bool> attached;
    for (int face = 0; face < 2; ++face)
        for (int i = 0; i < 2500; ++i) {
            const bool pushed = unit(rng) < 0.03;
            const double off = pushed ? (unit(rng) < 0.5 ? -1.0 : 1.0) * push(rng) : noise(rng);
            pco_test::append(xyz, across(rng), across(rng), face * thickness + off);
            attached.push_back(pushed);
        }
    const auto movedOffTheirFace = [&](const std::vector<double>& cloud) {
        int count = 0;
        for (std::size_t i = 0; i < attached.size(); ++i) {
            const double face = i < attached.size() / 2 ? 0.0 : thickness;
            count += !attached[i] && std::abs(cloud[3 * i + 2] - face) > std::abs(xyz[3 * i + 2] - face) + 0.1;
        }
        return count;
    };
    PlaneParams own_fits;
    own_fits.thin_parts = false;
    EXPECT_GT(movedOffTheirFace(projectToLocalPlanes(view(xyz), own_fits).xyz), 40);  // 65 when written
    // 21 with each face its own plane and σ, untrimmed; 3 when written.
    EXPECT_LT(movedOffTheirFace(projectToLocalPlanes(view(xyz), PlaneParams{}).xyz), 10);
}

TEST(PlaneProjection, AGroupOfAttachedOutliersComesBackOntoItsNeighboursSurface) {
    // A plane sampled at spacing 1 with noise of 0.5 spacings, and groups of four points 3.5 spacings (7 σ) above
    // it, on rings of radius 1.5: every member's own fit leans on the other three; the surface points around it,
    // whose neighbourhoods do not reach the group, have it off.
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 0.5);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    std::vector<double> xyz;
    for (int i = 0; i < 60; ++i)
        for (int j = 0; j < 60; ++j) pco_test::append(xyz, i + jitter(rng), j + jitter(rng), noise(rng));
    const std::size_t surface = xyz.size() / 3;
    for (int ci = 6; ci < 60; ci += 12)
        for (int cj = 6; cj < 60; cj += 12)
            for (int m = 0; m < 4; ++m)
                pco_test::append(xyz, ci + 0.5 + 1.5 * std::cos(m * M_PI / 2), cj + 0.5 + 1.5 * std::sin(m * M_PI / 2),
                                 3.5 + 0.3 * jitter(rng));
    const auto backOnTheSurface = [&](const std::vector<double>& cloud) {
        int back = 0;
        for (std::size_t i = surface; i < cloud.size() / 3; ++i) back += std::abs(cloud[3 * i + 2]) < 1.0;
        return back;
    };
    const auto p90 = [&](const std::vector<double>& cloud) {
        std::vector<double> off;
        for (std::size_t i = 0; i < surface; ++i) off.push_back(std::abs(cloud[3 * i + 2]));
        std::sort(off.begin(), off.end());
        return off[off.size() * 9 / 10];
    };
    PlaneParams own_fits;
    own_fits.neighbour_surfaces = false;
    const Projection stayed = projectToLocalPlanes(view(xyz), own_fits);
    const Projection back = projectToLocalPlanes(view(xyz), PlaneParams{});
    const int members = static_cast<int>(xyz.size() / 3 - surface);
    // Their own fits bring back 11 of the 100, the neighbours' surfaces 21 (the compact groups' own surfaces fail the
    // edge guard, which still decides).
    EXPECT_LT(backOnTheSurface(stayed.xyz), members / 5);
    EXPECT_GE(backOnTheSurface(back.xyz), backOnTheSurface(stayed.xyz) + members / 20);
    EXPECT_LE(p90(back.xyz), p90(xyz));  // the plane's samples no farther off than the noise put them
}

TEST(PlaneProjection, ThePlaneGuardKeepsASharpEdgeAtLowNoise) {
    // A strip 1 × 0.3, 2.3 spacings thick (the stage-2 benchmark's plate), sampled by area, with noise of 0.05
    // spacings along each face's normal. On its edges a quadric over ten neighbours bends round the corner and passes
    // the quadric's guard, which would move those samples several σ off the box; their planes fit no face.
    std::mt19937 rng(3);
    const double length = 1.0, width = 0.3;
    const int n = 30000;
    const double spacing = std::sqrt(2.0 * length * width / n), thickness = 2.3 * spacing, sigma = 0.05 * spacing;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> noise(0.0, sigma);
    const double faces = 2.0 * width + 2.0 * thickness;
    std::vector<double> xyz, truth;
    for (int i = 0; i < n; ++i) {
        const double x = length * u(rng), along = faces * u(rng), off = noise(rng);
        double y, z, dy = 0.0, dz = 0.0;
        if (along < width) y = along, z = 0.0, dz = 1.0;  // bottom
        else if (along < 2.0 * width) y = along - width, z = thickness, dz = 1.0;  // top
        else if (along < 2.0 * width + thickness) y = 0.0, z = along - 2.0 * width, dy = 1.0;  // a rim
        else y = width, z = along - 2.0 * width - thickness, dy = 1.0;  // the other
        pco_test::append(truth, x, y, z);
        pco_test::append(xyz, x, y + off * dy, z + off * dz);
    }
    // Distance to the box's surface in the y–z section, inside or outside.
    const auto offBox = [&](const double* p) {
        const double y = p[1], z = p[2];
        if (y > 0 && y < width && z > 0 && z < thickness)
            return std::min(std::min(y, width - y), std::min(z, thickness - z));
        return std::hypot(std::max({-y, y - width, 0.0}), std::max({-z, z - thickness, 0.0}));
    };
    std::vector<std::size_t> edge;  // samples within half a spacing of an edge, away from the strip's ends
    for (std::size_t i = 0; i < truth.size() / 3; ++i) {
        const double* t = &truth[3 * i];
        const double y = std::min(t[1], width - t[1]), z = std::min(t[2], thickness - t[2]);
        if (std::hypot(y, z) < 0.5 * spacing && t[0] > 3 * spacing && t[0] < length - 3 * spacing) edge.push_back(i);
    }
    const auto pushedOff = [&](const std::vector<double>& out) {  // edge samples moved over 3 σ farther off
        int count = 0;
        for (std::size_t i : edge) count += offBox(&out[3 * i]) - offBox(&xyz[3 * i]) > 3.0 * sigma;
        return count;
    };
    const auto meanOff = [&](const std::vector<double>& cloud) {
        double sum = 0.0;
        for (std::size_t i : edge) sum += offBox(&cloud[3 * i]);
        return sum / edge.size();
    };
    PlaneParams quadric_guard_only;
    quadric_guard_only.plane_guard_factor = 0.0;
    const Projection rounded = projectToLocalPlanes(view(xyz), quadric_guard_only);
    const Projection kept = projectToLocalPlanes(view(xyz), PlaneParams{});
    ASSERT_GT(edge.size(), 500u);
    EXPECT_GE(pushedOff(rounded.xyz), 5);  // 9 of some 900 here
    EXPECT_LE(pushedOff(kept.xyz), 2);     // 1
    EXPECT_LT(meanOff(kept.xyz), meanOff(rounded.xyz));
    EXPECT_LE(meanOff(kept.xyz), 1.02 * meanOff(xyz));  // the edge's samples about where the scanner put them
    EXPECT_TRUE(std::isinf(rounded.plane_guard));
    EXPECT_GT(kept.plane_guard, 0.0);
}

TEST(PlaneProjection, RejectsABadPlaneGuardFactor) {
    const auto xyz = pco_test::noisyPlane(100, 0.01, 2);
    PlaneParams params;
    params.plane_guard_factor = -1.0;
    EXPECT_THROW(projectToLocalPlanes(view(xyz), params), std::invalid_argument);
    params.plane_guard_factor = std::nan("");
    EXPECT_THROW(projectToLocalPlanes(view(xyz), params), std::invalid_argument);
}
