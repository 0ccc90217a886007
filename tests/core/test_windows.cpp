// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// A window of a larger cloud (PointsView::margin): the points it calls exact get the whole cloud's result.
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pco/density_outliers.h"
#include "pco/knn_index.h"
#include "pco/plane_projection.h"
#include "pco/two_stage.h"
#include "test_clouds.h"

using namespace pco;
using pco_test::append;
using pco_test::view;

namespace {

/// A noisy unit plane, strays above it and tight blobs of 12 points, one of them across x = 0.6.
std::vector<double> sceneWithStraysAndBlobs() {
    std::vector<double> xyz = pco_test::noisyPlane(20000, 0.001, 7);
    std::mt19937 rng(8);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 300; ++i) append(xyz, u(rng), u(rng), 0.05 + 0.5 * u(rng));
    std::normal_distribution<double> g(0.0, 0.002);
    for (double cx : {0.2, 0.45, 0.6, 0.8})
        for (int i = 0; i < 12; ++i) append(xyz, cx + g(rng), 0.5 + g(rng), 0.3 + g(rng));
    return xyz;
}

/// The points with x below \p edge, and each one's distance to that edge (the cloud ends on every other side).
struct Window {
    std::vector<double> xyz, margin;
    std::vector<std::size_t> source;  // index in the whole cloud
    PointsView view() const { return {xyz.data(), margin.size(), margin.data()}; }
};

Window windowBelow(const std::vector<double>& whole, double edge) {
    Window w;
    for (std::size_t i = 0; i < whole.size() / 3; ++i) {
        if (!(whole[3 * i] < edge)) continue;
        w.xyz.insert(w.xyz.end(), &whole[3 * i], &whole[3 * i] + 3);
        w.margin.push_back(edge - whole[3 * i]);
        w.source.push_back(i);
    }
    return w;
}

}  // namespace

TEST(Window, ExactPointsGetTheWholeCloudsStage1) {
    const std::vector<double> whole = sceneWithStraysAndBlobs();
    const DensityResult full = localDensity(view(whole), DensityParams{});
    const Window w = windowBelow(whole, 0.6);
    const DensityResult part = localDensity(w.view(), DensityParams{});
    const std::vector<std::uint8_t> exact_reasons = exactReasons(part, outlierReasons(part, 1.0));
    ASSERT_EQ(exact_reasons.size(), w.source.size());
    EXPECT_TRUE(full.pro_exact.empty());
    std::size_t exact = 0, inner = 0, inner_exact = 0, detached = 0;
    for (std::size_t i = 0; i < w.source.size(); ++i) {
        const std::size_t s = w.source[i];
        const bool on_plane = whole[3 * s + 2] < 0.01;
        if (on_plane && w.margin[i] > 0.1) inner_exact += exact_reasons[i], ++inner;
        if (w.margin[i] < 0.005) EXPECT_FALSE(exact_reasons[i]) << "a point at the window's edge cannot see its neighbours";
        if (!exact_reasons[i]) continue;
        ++exact;
        EXPECT_EQ(part.probability[i], full.probability[s]) << i;
        EXPECT_EQ(part.detached[i], full.detached[s]) << i;
        detached += part.detached[i];
    }
    EXPECT_EQ(inner_exact, inner) << "a tenth of the square from the edge, every surface point is exact";
    // The blob at x = 0.45 lies among strays: its points read the pro of strays beyond the window's edge.
    EXPECT_GE(detached, 12u) << "the blob at x = 0.2 is judged in the window, without its largest part";
    EXPECT_GT(exact, w.source.size() * 8 / 10);
    // The blob across the edge: its points in the window cannot tell their group's size.
    for (std::size_t i = 0; i < w.source.size(); ++i)
        if (std::abs(whole[3 * w.source[i]] - 0.6) < 0.01 && std::abs(whole[3 * w.source[i] + 2] - 0.3) < 0.01)
            EXPECT_FALSE(exact_reasons[i]);
    EXPECT_GT(part.largest_component, 5000u);
    // With δ, the strays pro removes are exact whatever their groups: their reason does not depend on them.
    const DensityParams defaults;
    const double delta = automaticThreshold(part.probability, defaults.density_scale);
    const std::vector<OutlierReason> reasons = outlierReasons(part, delta);
    const std::vector<std::uint8_t> exact_with_delta = exactReasons(part, reasons);
    const std::vector<OutlierReason> full_reasons = outlierReasons(full, delta);
    std::size_t sparse_exact_only_so = 0;
    for (std::size_t i = 0; i < reasons.size(); ++i) {
        if (exact_with_delta[i]) EXPECT_EQ(reasons[i], full_reasons[w.source[i]]);
        sparse_exact_only_so += reasons[i] == OutlierReason::Sparse && exact_with_delta[i] && !part.group_exact[i];
    }
    EXPECT_GT(sparse_exact_only_so, 0u);
}

TEST(Window, TheNeighbourhoodsOfWhatAStrayReadsAreWindowEnough) {
    // A window of balls: around a stray and the points its decision reads (its k neighbours and theirs), each
    // ball as wide as its centre's k-th neighbour distance, a millionth more. A point's margin is how deep it
    // lies in a ball. The stray's neighbours' statistics read beyond its own ball: judged from one ball
    // around the deciding point, such a window would never do.
    const std::vector<double> whole = sceneWithStraysAndBlobs();
    const std::size_t n = whole.size() / 3;
    const DensityParams defaults;
    const int k = defaults.k_neighbors;
    const Stage1Selection full = selectOutliers(view(whole), defaults, 0.0);
    const KnnIndex index(view(whole));
    std::vector<std::uint32_t> found(k + 1), scratch(k + 2);
    std::vector<double> dist_sq(k + 1), scratch_sq(k + 2);
    auto nearest = [&](std::size_t i) {
        index.neighborsOf(i, k, found.data(), dist_sq.data(), scratch.data(), scratch_sq.data());
        return std::vector<std::uint32_t>(found.begin(), found.begin() + k);
    };
    std::size_t judged = 0;
    for (std::size_t stray = 20000; stray < 20300; stray += 30) {
        if (whole[3 * stray + 2] < 0.2) continue;
        std::vector<std::uint8_t> centre(n, 0);
        centre[stray] = 1;
        for (std::uint32_t j : nearest(stray)) {
            centre[j] = 1;
            for (std::uint32_t l : nearest(j)) centre[l] = 1;
        }
        std::vector<double> margin(n, -1.0);
        for (std::size_t c = 0; c < n; ++c) {
            if (!centre[c]) continue;
            nearest(c);
            const double radius = std::sqrt(dist_sq[k - 1]) * (1.0 + 1e-6);
            for (std::size_t p = 0; p < n; ++p) {
                const double dx = whole[3 * p] - whole[3 * c], dy = whole[3 * p + 1] - whole[3 * c + 1],
                             dz = whole[3 * p + 2] - whole[3 * c + 2];
                margin[p] = std::max(margin[p], radius - std::sqrt(dx * dx + dy * dy + dz * dz));
            }
        }
        Window w;
        std::size_t at = 0;
        for (std::size_t p = 0; p < n; ++p) {
            if (!(margin[p] >= 0.0)) continue;
            if (p == stray) at = w.source.size();
            w.xyz.insert(w.xyz.end(), &whole[3 * p], &whole[3 * p] + 3);
            w.margin.push_back(margin[p]);
            w.source.push_back(p);
        }
        ASSERT_LT(w.source.size(), n / 2) << "a window of neighbourhoods, not the cloud";
        const Stage1Selection part = selectOutliers(w.view(), defaults, 0.0);
        const std::vector<std::uint8_t> exact = exactReasons(part.density, part.reasons);
        EXPECT_TRUE(part.density.pro_exact[at]) << stray;
        if (!exact[at]) continue;
        ++judged;
        EXPECT_EQ(part.density.probability[at], full.density.probability[stray]) << stray;
        EXPECT_EQ(part.reasons[at], full.reasons[stray]) << stray;
    }
    EXPECT_GE(judged, 5u) << "most strays' groups are judged in their window too";
}

TEST(Window, CrownsAttachedToTheGroundAreJudgedAsInTheWholeCloud) {
    const std::vector<double> whole = pco_test::groundWithCrowns();
    const DensityResult full = localDensity(view(whole), DensityParams{});
    for (double edge : {3.6, 1.15}) {  // the crowns well inside; then the window's edge through them
        const Window w = windowBelow(whole, edge);
        const DensityResult part = localDensity(w.view(), DensityParams{});
        const double threshold = automaticThreshold(part.probability, DensityScale::Surroundings);
        const std::vector<std::uint8_t> exact = exactReasons(part, outlierReasons(part, threshold));
        std::size_t crown_exact = 0, crowns = 0;
        for (std::size_t i = 0; i < w.source.size(); ++i) {
            const std::size_t s = w.source[i];
            if (s < 1600 || s >= 1650) continue;
            ++crowns;
            crown_exact += exact[i];
            if (exact[i]) EXPECT_EQ(part.detached[i], full.detached[s]) << s;
        }
        if (edge > 2.0) EXPECT_EQ(crown_exact, crowns) << "every crown point sees what it attaches to";
        else EXPECT_LT(crown_exact, crowns) << "a crown cut by the edge cannot tell its group";
    }
}

TEST(Window, AGroupAttachedToTheGroundIsExactThoughGroupsAttachedToItLeaveTheWindow) {
    // A row of crowns 0.55 apart, each attached to the one before, the first also to the ground; the ground
    // ends at x = 3.9, the row goes on to x = 6.5.
    std::vector<double> whole = pco_test::groundWithCrowns();
    whole.resize(3 * 1600);
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    constexpr int kCrowns = 11, kCrownPoints = 25;
    for (int c = 0; c < kCrowns; ++c) pco_test::appendCrown(whole, {1.0 + 0.55 * c, 2.0, 0.45}, rng, g, u);
    const DensityResult full = localDensity(view(whole), DensityParams{});
    for (std::size_t i = 1600; i < full.detached.size(); ++i) ASSERT_FALSE(full.detached[i]) << i;
    const Window w = windowBelow(whole, 5.0);
    const DensityResult part = localDensity(w.view(), DensityParams{});
    const double threshold = automaticThreshold(part.probability, DensityScale::Surroundings);
    const std::vector<std::uint8_t> exact = exactReasons(part, outlierReasons(part, threshold));
    std::size_t first_exact = 0, cut_exact = 0;
    for (std::size_t i = 0; i < w.source.size(); ++i) {
        const std::size_t crown = w.source[i] < 1600 ? kCrowns : (w.source[i] - 1600) / kCrownPoints;
        if (crown == 0) first_exact += exact[i] && !part.detached[i];
        if (crown == 7) cut_exact += exact[i];
    }
    EXPECT_EQ(first_exact, std::size_t(kCrownPoints)) << "its attachment to the ground is the whole cloud's";
    EXPECT_EQ(cut_exact, 0u) << "a crown cut by the edge cannot tell its group";
}

TEST(Window, AGroupAttachedToASparserPartIsExactWhereThatPartIsLargeInTheWindow) {
    // The object over the sparser row attaches because the row has 80 points: a window holding 60 of them
    // knows; one holding 26 cannot tell whether the rest lies beyond its edge. On 10 neighbours, so that the
    // row's neighbourhoods do not span it.
    const std::vector<double> whole = pco_test::crownOverASparseRow();
    DensityParams params;
    params.k_neighbors = 10;
    const DensityResult full = localDensity(view(whole), params);
    for (std::size_t i = 1680; i < full.detached.size(); ++i) ASSERT_FALSE(full.detached[i]) << i;
    for (double edge : {18.0, 11.0}) {
        const Window w = windowBelow(whole, edge);
        const DensityResult part = localDensity(w.view(), params);
        const double threshold = automaticThreshold(part.probability, DensityScale::Surroundings);
        const std::vector<std::uint8_t> exact = exactReasons(part, outlierReasons(part, threshold));
        std::size_t crown_exact = 0;
        for (std::size_t i = 0; i < w.source.size(); ++i) {
            if (w.source[i] < 1680) continue;
            crown_exact += exact[i];
            if (exact[i]) EXPECT_FALSE(part.detached[i]) << w.source[i];
        }
        EXPECT_EQ(crown_exact, edge > 15.0 ? 25u : 0u) << edge;
    }
}

TEST(Window, ContextPointsServeAsNeighboursOnly) {
    const std::vector<double> whole = sceneWithStraysAndBlobs();
    const Window w = windowBelow(whole, 0.6);
    std::vector<std::uint8_t> context(w.source.size());
    for (std::size_t i = 0; i < context.size(); ++i) context[i] = whole[3 * w.source[i]] >= 0.5 ? kNeighbourPoint : kOwnPoint;
    PointsView with_context = w.view();
    with_context.role = context.data();
    for (DensityScale scale : {DensityScale::Surroundings, DensityScale::Point}) {
        DensityParams params;
        params.density_scale = scale;
        const double delta = scale == DensityScale::Point ? 0.6 : 0.0;
        const Stage1Selection full = selectOutliers(view(whole), params, delta);
        const Stage1Selection all = selectOutliers(w.view(), params, delta);
        const Stage1Selection part = selectOutliers(with_context, params, delta);
        const std::vector<std::uint8_t> exact_all = exactReasons(all.density, all.reasons);
        const std::vector<std::uint8_t> exact_part = exactReasons(part.density, part.reasons);
        std::size_t own = 0, exact = 0;
        for (std::size_t i = 0; i < context.size(); ++i) {
            if (context[i] != kOwnPoint) {
                EXPECT_FALSE(exact_part[i]);
                continue;
            }
            ++own;
            EXPECT_LE(exact_part[i], exact_all[i]) << "a point without pro makes no result exact";
            // A point that may lie among strays reads its k neighbours' pro: a neighbour-only point among them
            // leaves it inexact. A surface point a tenth from the context reads none.
            if (whole[3 * w.source[i] + 2] < 0.01 && whole[3 * w.source[i]] < 0.4) {
                EXPECT_EQ(exact_part[i], exact_all[i]) << "the context's points are measured where they are needed";
                EXPECT_TRUE(exact_part[i]) << "the halo holds all a surface point needs";
            }
            if (!exact_part[i]) continue;
            ++exact;
            EXPECT_EQ(part.density.probability[i], full.density.probability[w.source[i]]);
            EXPECT_EQ(part.reasons[i], full.reasons[w.source[i]]);
        }
        EXPECT_GT(exact, own * 95 / 100);
    }
}

TEST(Window, ExactPointsGetTheWholeCloudsPlanes) {
    const std::vector<double> whole = pco_test::noisyPlane(20000, 0.002, 3);
    PlaneParams params;
    params.max_surface_variation = 1.0;  // the unguarded projection, whose guard a tiled run applies after
    params.noise_guard_factor = 0.0;
    const Projection full = projectToLocalPlanes(view(whole), params);
    const Window w = windowBelow(whole, 0.5);
    const Projection part = projectToLocalPlanes(w.view(), params);
    ASSERT_EQ(part.variation.size(), w.source.size());
    ASSERT_EQ(part.exact.size(), w.source.size());
    std::size_t exact = 0;
    for (std::size_t i = 0; i < w.source.size(); ++i) {
        if (w.margin[i] < 0.002) EXPECT_FALSE(part.exact[i]);
        if (!part.exact[i]) continue;
        ++exact;
        const std::size_t s = w.source[i];
        for (int c = 0; c < 3; ++c) EXPECT_EQ(part.xyz[3 * i + c], full.xyz[3 * s + c]);
    }
    EXPECT_GT(exact, w.source.size() * 9 / 10);
    EXPECT_TRUE(full.variation.empty());
    // Context points are not fitted; the others' planes stay the same.
    std::vector<std::uint8_t> context(w.source.size());
    for (std::size_t i = 0; i < context.size(); ++i) context[i] = w.margin[i] < 0.05 ? kScoredPoint : kOwnPoint;
    PointsView with_context = w.view();
    with_context.role = context.data();
    const Projection fitted = projectToLocalPlanes(with_context, params);
    for (std::size_t i = 0; i < context.size(); ++i) {
        if (context[i] != kOwnPoint) {
            EXPECT_TRUE(std::isnan(fitted.variation[i]) && !fitted.exact[i]);
            for (int c = 0; c < 3; ++c) EXPECT_EQ(fitted.xyz[3 * i + c], w.xyz[3 * i + c]);
        } else {
            EXPECT_EQ(fitted.exact[i], part.exact[i]);
            EXPECT_EQ(fitted.variation[i], part.variation[i]);
        }
    }
}

TEST(Window, BothStagesInOneWindowGiveTheWholeCloudsPointsAndPlanes) {
    const std::vector<double> whole = sceneWithStraysAndBlobs();
    PlaneParams open_guard;  // the window leaves the guard to its caller: compare with a guard that passes all
    open_guard.max_surface_variation = 1.0;
    open_guard.noise_guard_factor = 0.0;
    const TwoStageResult full = removeOutliersTwoStage(view(whole), DensityParams{}, 0.0, open_guard, true);
    std::vector<std::size_t> full_row(full.outliers.size());
    for (std::size_t i = 0, row = 0; i < full.outliers.size(); ++i)
        if (!full.outliers[i]) full_row[i] = row++;
    Window w = windowBelow(whole, 0.6);
    std::vector<std::uint8_t> role(w.source.size());
    for (std::size_t i = 0; i < role.size(); ++i) {
        const double x = whole[3 * w.source[i]];
        role[i] = x < 0.5 ? kOwnPoint : x < 0.55 ? kScoredPoint : kNeighbourPoint;
    }
    PointsView window = w.view();
    window.role = role.data();
    const TwoStageResult part = removeOutliersTwoStage(window, DensityParams{}, 0.0, PlaneParams{}, true);
    ASSERT_EQ(part.exact.size(), role.size());
    ASSERT_EQ(part.variation.size(), part.kept_xyz.size() / 3);
    ASSERT_EQ(part.sheet_exact.size(), role.size());  // thin_parts is on by default
    EXPECT_TRUE(std::isinf(part.guard));
    std::size_t own = 0, exact = 0, moved = 0;
    for (std::size_t i = 0, row = 0; i < role.size(); ++i) {
        const bool kept = !part.outliers[i];
        const std::size_t my_row = row;
        row += kept;
        if (role[i] != kOwnPoint) {
            if (role[i] == kNeighbourPoint) EXPECT_FALSE(part.exact[i]);
            continue;
        }
        ++own;
        if (!part.exact[i]) continue;
        const std::size_t s = w.source[i];
        ASSERT_EQ(part.reasons[i], full.reasons[s]) << i;
        if (part.sheet_exact[i]) EXPECT_TRUE(part.plane_exact[i]) << "a second look reads the point's own plane too";
        if (kept && !part.plane_exact[i]) continue;
        ++exact;
        if (!kept) continue;
        for (int c = 0; c < 3; ++c) EXPECT_EQ(part.kept_xyz[3 * my_row + c], full.kept_xyz[3 * full_row[s] + c]);
        moved += part.kept_xyz[3 * my_row + 2] != w.xyz[3 * i + 2];
    }
    EXPECT_GT(exact, own * 95 / 100);
    EXPECT_GT(moved, 100u);
}

TEST(Window, RejectsWhatIsSetOverTheWholeCloud) {
    const std::vector<double> whole = pco_test::noisyPlane(2000, 0.001, 5);
    const Window w = windowBelow(whole, 0.5);
    DensityParams global;
    global.density_scale = DensityScale::Global;
    EXPECT_THROW(localDensity(w.view(), global), std::invalid_argument);
    DensityParams with_viewpoint;
    with_viewpoint.use_viewpoint = true;
    EXPECT_THROW(localDensity(w.view(), with_viewpoint), std::invalid_argument);
    EXPECT_THROW(removeOutliersTwoStage(w.view(), global, 0.0, PlaneParams{}, true), std::invalid_argument);
}
