// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>

/// Point-cloud outlier removal after Ning et al., PLOS ONE 2018 (doi 10.1371/journal.pone.0201280).
/// The core knows nothing of MeshLab or Qt: points in, numbers out.
namespace pco {

/// Read-only view of n points stored as n×3 row-major doubles (x0 y0 z0 x1 y1 z1 …).
struct PointsView {
    const double* data = nullptr;
    std::size_t size = 0;
    /// Set when the points are a window of a larger cloud (a tile and a halo of its neighbours): each
    /// point's distance to the edge of the window, beyond which the cloud goes on unseen (infinity
    /// where the cloud ends too). Stages 1 and 2 then tell which points' results are exact, the ones
    /// the whole cloud would give, because everything they depend on lies nearer than that.
    const double* margin = nullptr;
    /// With margin, optionally: what each point is for (WindowRole); null: every point is the window's own.
    const std::uint8_t* role = nullptr;

    const double* point(std::size_t i) const { return data + 3 * i; }
};

/// What a point of a window is for (PointsView::role). A halo's points are scored when the window's
/// own points need to know whether stage 1 keeps them (stage 2 reads its kept neighbours), and else
/// serve as neighbours only, measured where a scored point needs them: most of the halo then costs nothing.
enum WindowRole : std::uint8_t {
    kOwnPoint = 0,        ///< scored by stage 1 and projected by stage 2
    kScoredPoint = 1,     ///< scored by stage 1 (its results exact or not), not projected
    kNeighbourPoint = 2,  ///< a neighbour only: no results of its own (not exact)
};

/// Called on the calling thread with a percentage in [0, 100], at most about 100 times per pass.
/// Returning false cancels the computation, which then throws Cancelled.
using ProgressFn = std::function<bool(int percent)>;

/// Thrown when a ProgressFn asked to stop.
struct Cancelled : std::runtime_error {
    Cancelled() : std::runtime_error("cancelled by the user") {}
};

/// The scale d̄ that divides the neighbour distances in Eq 2 of the paper.
enum class DensityScale : int {
    /// Mean kNN distance of the points' own neighbours (d̄ of each q_j, averaged): a point is
    /// compared with how tightly its neighbours are packed, so uneven density does not read as
    /// outliers. The default before the scanner benchmark (see README "Reading the paper").
    Neighborhood = 0,
    /// Mean kNN distance over the whole cloud: the same d̄ for every point.
    Global = 1,
    /// The point's own d̄_i (Eq 1), the literal reading: scale-free, pro stays in [0, 1 − 1/e].
    Point = 2,
    /// The default. Eq 2 over the point's kSpacingNeighbors nearest neighbours, with d̄ the spacing
    /// of the densest part of its surroundings: the (k / kSurroundingsRankDivisor)-th smallest
    /// spacing (mean distance to the kSpacingNeighbors nearest) among its k neighbours. A point is
    /// judged by the gap to its nearest neighbours against the sampling around it, which stays
    /// right along scan rows, at grazing angles and on lines (poles, wires), whatever the range.
    Surroundings = 3,
};

/// The scales in their order, by the names the dialog, Python and the command line show.
constexpr int kDensityScaleCount = 4;
inline const char* densityScaleName(DensityScale scale) {
    static const char* const names[kDensityScaleCount] = {"Neighborhood", "Global", "Point", "Surroundings"};
    return names[static_cast<int>(scale)];
}

/// Neighbours whose mean distance is a point's spacing under DensityScale::Surroundings: the nearest
/// three are about one sampling step away on a surface, a scan row or a line alike, and their mean
/// varies less than the nearest one's on randomly sampled surfaces.
constexpr int kSpacingNeighbors = 3;
/// The surroundings' scale is the k / kSurroundingsRankDivisor-th smallest of the k neighbours'
/// spacings (the 10th of 50; at least the first): a low rank finds the surface next to a stray; a
/// lower one makes randomly sampled surfaces lose points (a Poisson-sampled plane at k = 50: 3 % at
/// rank 5, 0.3 % at rank 10 with two spacing neighbours, 0.02 % with three).
constexpr int kSurroundingsRankDivisor = 5;
/// Under DensityScale::Surroundings a point that scores pro ≥ kDenseSurfaceCandidate (its nearest
/// neighbours two surrounding spacings away) is checked against the plane of its densest neighbours (the
/// k / kSurroundingsRankDivisor that set the scale). When those lie on a flat patch (surface variation
/// at most kDenseSurfaceFlatness) and the point lies on its plane (within kDenseSurfaceSigmas of their
/// spread off it, plus kDenseSurfaceSlack surrounding spacings), the point is a sparser part of the same
/// surface, as where sampling density falls off across a map or a sphere, and it is judged against its
/// own spacing instead (Eq 2 over the same neighbours with d̄ its own spacing: pro near 0.6). A stray
/// lies off the plane. Measured on the CGAL scans poste_france and radar, which sample a plane and a
/// sphere unevenly, and on the labelled benchmark (benchmarks/RESULTS.md).
/// On a curved surface the plane of a dense patch misses a sparse point several patch widths away (by
/// distance² / 2 × the radius of curvature): when the point lies off the plane, and the patch is a sheet
/// (its middle eigenvalue at least kDenseSurfaceMinWidth of its largest: not one scan row, along which a
/// quadric fits exactly) whose quadric height field (fitQuadric, extrapolated) leaves at most
/// kDenseSurfaceCurvedShare of the plane's residual variance (curvature, not noise, is what the plane
/// misses), the quadric's height at the point is judged instead, with the same tolerance. On the CGAL
/// sphere radar (noise-free, sampled in rows of dense patches) it keeps 666 of the 747 points the plane
/// removed; on noisy clouds a quadric rarely halves a patch's residual: 0–1 of about 800 sparse outliers
/// per labelled cloud (bunny, box, cow, bone) were kept so; on the scanner benchmark's tuning runs and
/// facade medium 1 without a scanner position 1–13 mixed pixels each, with it 0–1 (a throwaway numpy model).
constexpr double kDenseSurfaceCandidate = 0.8646647167633873;  // 1 − exp(−2)
constexpr double kDenseSurfaceFlatness = 0.02;
constexpr double kDenseSurfaceSigmas = 3.0;
constexpr double kDenseSurfaceSlack = 0.1;
constexpr double kDenseSurfaceMinWidth = 0.001;
constexpr double kDenseSurfaceCurvedShare = 0.25;
/// A real surface always holds a direction across the line of sight, along which the scanner samples
/// it one angular step apart at nearly the same range; so do wires and poles. A mixed pixel floats
/// between two surfaces, and its nearest neighbours differ from it in range. The step is estimated as
/// the median over the cloud of spacing / range; a point whose mean range difference to its nearest
/// neighbours exceeds this many steps (times its range) is a veil point (measured on the scanner
/// benchmark's tuning runs: 2 removes tree canopy, 4 keeps more mixed pixels).
constexpr double kVeilRatio = 3.0;
/// A veil is a sheet along the line of sight: mixed pixels along a depth edge, each on its own ray at a
/// random range between the two surfaces. A point whose kVeilSheetNeighbors nearest neighbours lie on a
/// sheet (the middle eigenvalue of their covariance, with the point, above kVeilSheetSpread times the
/// largest) whose normal is within kVeilSheetCosine of square to the line of sight (more than 88° from
/// it) is a veil point from kVeilSheetRatio steps of mean range difference on, not kVeilRatio. A real
/// surface seen that edge-on is sampled in rows 30 times farther apart than its points along them: its
/// nearest neighbours lie on one row, not on a sheet. A wire's or an oblique row's two nearest neighbours
/// lie on opposite sides of the point (more than kVeilLineDegrees apart, seen from it): those stay.
/// Chosen on the scanner benchmark's tuning runs and nine others (benchmarks/RESULTS.md): F1 with the
/// viewpoint up 0.02–0.06 on every scene with ground; a spread of 0.1 or a cosine of 0.05 cost the wire
/// and the tree canopy more.
/// A surface point has a neighbour on an adjacent ray, within kVeilContinuationSteps angular steps of its
/// own, whose range lies within kVeilRatio steps of its range: every surface holds a direction square to
/// the line of sight, one row or column of the scan along it. A mixed pixel often has none: its adjacent
/// rays hit the two surfaces it lies between, or other mixed pixels at random ranges, while its nearest
/// neighbours in space are the mixed pixels a few rays away at about its range. Such a point is a veil
/// point from kVeilUncontinuedRatio steps of mean range gap to its nearest neighbours on (not kVeilRatio)
/// when it and its k neighbours lie nearly on a sheet or a line (surface variation at most
/// kVeilUncontinuedFlatness): a tree canopy's leaves, each hit by one ray between others at other ranges,
/// look exactly like mixed pixels from the scanner, but fill a volume. The range gap keeps dashed rails
/// and poles, whose nearest neighbours lie two steps away at the same range.
/// Chosen on the scanner benchmark's tuning runs and facade medium 1, street coarse 1, objects coarse 1,
/// facade coarse 4 (throwaway runs of the reference; the result in benchmarks/RESULTS.md): without the
/// flatness condition much of every canopy went, with 0.1 for it a crown's edge leaves went (core test
/// WithAViewpointACanopysLeavesStay), without the range gap rail bars' ends went (core test
/// APointNoAdjacentRayContinuesIsAVeilPointAndADashedBarIsNot), with a reach of 2.5 steps the gain was gone.
constexpr double kVeilContinuationSteps = 1.5;
constexpr double kVeilUncontinuedRatio = 1.0;
constexpr double kVeilUncontinuedFlatness = 0.05;
/// Behind a tree canopy nearly every pixel is a depth edge, and its mixed pixels fill the volume between the leaves
/// and the surface behind them, as densely as the canopy fills its own: the flatness bound above spares them. But a
/// leaf is hit by several adjacent rays, so most of a canopy's points are continued by a neighbour and a leaf hit
/// once lies among them, while mixed pixels lie among mixed pixels. So a point no neighbour continues, over
/// kVeilUncontinuedRatio steps of range gap, is also a veil point when fewer than kVeilVolumeContinuedShare of its
/// k neighbours are continued so. Chosen on nine runs of the scanner benchmark already seen (the tuning runs' street
/// three, objects fine 1, facade medium 1, fine 1, fine 4 and coarse 4, street medium 4; there the canopies' leaves
/// are continued at 52–84 %, their neighbours' share at the 10th percentile 0.3–0.56, that of the mixed pixels kept
/// behind a canopy 0.08–0.16 at the median) with a throwaway numpy model over the reference: F1 with the viewpoint
/// on facade medium 1 0.735 → 0.816, fine 1 0.803 → 0.853, fine 4 0.787 → 0.851, street fine 1 0.914 → 0.929, for
/// 4 more leaves removed over the nine (a share of 0.1: none and two thirds of the gain; 0.2: 13; 0.25: 35); the
/// street's tree moved to 45 and 60 m lost no leaf at the medium and coarse settings. Core test
/// WithAViewpointTheMixedPixelsFillingTheVolumeBehindACrownAreVeilPoints.
constexpr double kVeilVolumeContinuedShare = 0.15;
/// The test above reads a point's nearest neighbours in space, and a mixed pixel's are often mixed pixels on
/// nearby rays at about its range, which continue it. Its adjacent rays do not: a point is also a veil point from
/// kVeilUncontinuedRatio steps of mean range gap on when it and its k neighbours lie on a sheet or a line (surface
/// variation at most kVeilRayFlatness) and of its kVeilRayNeighbors nearest rays (unit vectors from the scanner)
/// within kVeilContinuationSteps steps none returns within kVeilRayRangeSteps steps (times its range) of its range,
/// and none (q1) lines up with one of its own (q2, the nearest to the ray beyond q1, within kVeilRayAlignSteps
/// steps of it) so that 2 r1 − r2 does: a surface's range continues onto an adjacent ray, flat or in a straight
/// line (grazing ground, oblique walls); a mixed pixel's jumps to the surfaces on either side. An object's
/// silhouette, seen at grazing incidence, curves away in range from one ray to the next: its neighbourhoods are
/// less flat than the veil's. A wall seen through the gaps of a canopy has no adjacent ray on the wall, but its
/// nearest neighbours lie at its range (core test WithAViewpointACanopysLeavesStay). Chosen on runs already seen
/// (street fine, medium and coarse 1, objects fine, medium and coarse 1, facade medium 1) with a throwaway numpy
/// model, then the reference: F1 with the viewpoint up 0.008, 0.018 and 0.029 on the street runs and 0.013 on the
/// facade, down 0.002 and 0.001 on objects fine and medium 1, whose silhouettes lost 0.05 and 0.03 % more of their
/// points; a flatness bound of 0.05 lost 0.09–0.19 %, no first-order continuation 0.5 %, a looser continuation for
/// silhouettes (a range rising faster along three rays) lost the street's gain and 2.6–3.6 % of its poles, and no
/// range gap (0.002–0.010 more F1) the wall behind the core test's canopy (benchmarks/RESULTS.md).
constexpr int kVeilRayNeighbors = 8;
constexpr double kVeilRayRangeSteps = 1.0;
constexpr double kVeilRayAlignSteps = 0.5;
constexpr double kVeilRayFlatness = 0.02;
/// Mixed pixels at one depth edge lie at random ranges between its two surfaces, and two of them on adjacent rays
/// now and then at about the same range: each continues the other, and nothing else. A continuation by one
/// adjacent ray does not count when the two are a lone pair between two surfaces: of each one's adjacent rays only
/// the other returns within kVeilPairSteps steps (times its range), and another returns farther than that. A
/// surface's range continues onto more than one adjacent ray, and one seen at grazing incidence (a silhouette,
/// whose range rises by a few steps from ray to ray) onto rays within a few steps; a surface seen through a gap
/// in a nearer one (two rays between rail bars) has no farther return beside it. Chosen on every terrestrial run
/// of the scanner benchmark's seed 1 with a throwaway numpy model (3 steps removed silhouette points of objects
/// medium 1's sphere, 4 none), checked with the reference on the street runs of seeds 2 and 3 and the terrestrial
/// runs of seeds 4–6, and, after the first full run, on objects medium 3, where two points of a sphere seen
/// between rail bars went (the farther return); core test TwoMixedPixelsThatContinueOnlyEachOtherAreVeilPoints
/// (0 of its 50 paired mixed pixels without the rule).
constexpr double kVeilPairSteps = 4.0;
constexpr int kVeilSheetNeighbors = 10;
constexpr double kVeilSheetSpread = 0.2;
constexpr double kVeilSheetCosine = 0.03;
constexpr double kVeilSheetRatio = 2.0;
constexpr double kVeilLineDegrees = 150.0;
/// A scan from one station samples by angle: a point's nearest neighbour lies one angular step Δ times its
/// range away, whatever the surface, its range or its incidence (along a row on the ground, across rows on
/// a wall). The station is then the position c for which log(gap / ‖p − c‖) is nearly constant: it is found by a
/// robust least-squares fit over kViewpointSamplePoints points spread over the cloud's order, and taken for
/// the viewpoint only when that spread (the median absolute deviation) is at most kViewpointMaxSpread and
/// the ranges from it vary enough to place it (90th over 10th percentile at least kViewpointMinRangeRatio).
/// Measured (benchmarks/RESULTS.md): the 54 simulated terrestrial scans spread 0.011–0.020 with range ratios
/// of 6.5–10.8 and are placed 0.4–1.1 m from the station (the gaps along a row are a step times the range's
/// horizontal part: the fit leans towards the ground; the veil test scores about the same with the true
/// station moved by 1 m); airborne passes (ratios ≤ 1.02), clouds sampled by area (0.36–0.41), two stations
/// merged, the CGAL scans and face000 (0.02–0.11 at ratios ≤ 1.35, or ≥ 0.27): none taken.
/// kViewpointMaxSpread is also the fit's Huber scale.
constexpr int kViewpointSamplePoints = 10000;
constexpr double kViewpointMaxSpread = 0.05;
constexpr double kViewpointMinRangeRatio = 2.0;
/// No station is fitted to fewer usable sample points (a nearest gap above 0): on a few points the four
/// parameters flatten the residuals by chance: before this floor, 12 points drawn uniformly in a unit cube
/// fitted one about once in 20 (the draws of tests/python/test_robustness.py fail on that core). In throwaway
/// draws (the seventeenth session's closing note) 20 points fitted one once in 200, 30 to 100 points never in
/// 1000, and random subsets of 20 to 99 points of the CGAL scans never.
constexpr int kViewpointMinFitPoints = 100;
/// Under DensityScale::Surroundings, a point that its density or the veil test would remove stays when it lies on
/// a line through kLineSideMembers or more of its kLineNeighbors nearest neighbours on each side of it, each
/// within kLineDegrees of the line as seen from it: a wire the scanner hits on some rows only (dashes several
/// angular steps apart), sparse for the sampling around it, its range changing along it. Dust and sky returns
/// see their neighbours on one side (a distant surface); veil points see them spread over a sheet. On the
/// scanner benchmark's street runs of seed 1 the wire's loss fell from 9–80 % to 3–30 % of its points
/// (benchmarks/RESULTS.md; one point a side kept sky returns seen across a gap from a distant surface, 8° kept
/// more of the wire and fewer mixed pixels went).
/// With a viewpoint the line must run more than kLineSightDegrees from the line of sight: the mixed pixels
/// along one column of rays at a depth edge line up along their rays.
/// A line's last points have members on one side only: such a point stays when one of its kLineNeighbors nearest
/// has it among its own and lies on a line along the direction to it (the wire's ends by its poles; on the
/// street runs of seed 1 already seen, the wire's loss fell from 3–30 % to 0–10 %). A stray far from a line sees
/// it across, not along, and is none of its points' nearest.
/// Where the line's other points are not among the last point's kLineNeighbors nearest (crowded out by a pole beside
/// the wire's end) or the dash before it is too short for kLineDegrees, it stays when one of its k nearest, kept
/// itself (by its density or as a structure, a line's end above included) and with it among its own kLineNeighbors
/// nearest, has kLineEndMembers kept points behind it on the line towards it. On the street runs already seen
/// (coarse 1, medium 4) the wire's last point went. A numpy model over the reference kept it there, and a rail point
/// on objects fine 2, on every street and objects run of seeds 1 and 2 (with the true viewpoint and without) and
/// facade fine 1 and 2 and medium 1 (without), at the cost of 0–3 more mixed pixels or sky returns kept a run. With
/// 2 points behind it kept up to 36 more (street fine 1 and 2 without a viewpoint: mixed pixels that continue the far
/// ground's scan rows); counting points behind whether kept or not, 7 on street medium 4.
constexpr int kLineEndMembers = 3;
constexpr int kLineNeighbors = 10;
constexpr double kLineDegrees = 5.0;
constexpr int kLineSideMembers = 2;
constexpr double kLineSightDegrees = 20.0;
/// A veil point that its density keeps stays when it and its k neighbours fill a volume (surface variation above kVolumeVariation) and
/// fewer than kVolumeRemovedShare of them are removed by their density or the veil test: a leaf of a tree
/// canopy, seen alone between leaves at other ranges. Mixed pixels lie among other mixed pixels or by one
/// surface's edge. Not for sparse points: dust in front of a surface sees a volume of kept points too. On the
/// facade scene (medium, seed 1) the canopy's loss fell from 3.2 % to 1.4 % (benchmarks/RESULTS.md).
constexpr double kVolumeVariation = 0.1;
constexpr double kVolumeRemovedShare = 0.1;
/// A point that its density or the veil test would remove stays, whatever its density, when it lies inside a
/// volume of kept points: its k neighbours without it fill a volume (surface variation above kVolumeVariation),
/// fewer than kInsideVolumeRemovedShare of them are removed by their density or the veil test, and it lies within
/// kInsideVolumeSigmas of their spread from their centroid along each of their principal axes, and its gap to the
/// nearest is at most kInsideVolumeGapRatio times the median of their spacings (distance to their kGraphNeighbors-th
/// nearest): a leaf of a tree canopy hit once, as far from the next leaves as they lie from one another. A stray in
/// the cavity of a closed surface lies farther from it than the surface's points lie from one another. Dust in front of a surface and sky returns beyond one lie
/// off the sheet their neighbours form; a canopy's outermost leaves lie outside their neighbours too, and may go.
/// A small group that stands apart (kMinAttachedGroup points or more)
/// stays when half its points lie so, judged against its neighbours outside the group. Chosen on facade fine 1 (a
/// seen run) and checked on the tuning runs and airborne medium 1; in a throwaway estimate on facade fine 1, an
/// inside bound of 1.5 kept five times as many outliers other than the mixed pixels among the leaves (which lie
/// among them as leaves do), a share of 0.3 four times as many. Measured (benchmarks/RESULTS.md): facade fine 1's
/// canopy lost 2.8 % of its points, not 6.9 %; on the held-out runs the worst object 2.6 %, not 6.6 %, for 0.003
/// of F1.
constexpr double kInsideVolumeRemovedShare = 0.2;
constexpr double kInsideVolumeSigmas = 1.0;
constexpr double kInsideVolumeGapRatio = 1.25;
/// With a viewpoint, a point that its density, the veil test or its small group would remove stays when it lies on
/// the near side of a volume of kept points, seen from the scanner: none of its kVeilRayNeighbors nearest rays
/// within kVeilContinuationSteps steps (at least two) returns more than kNearSideSteps steps (times its range)
/// nearer, so nothing lies in front of it; its k neighbours' centroid lies beyond it along its ray, and across the
/// ray it lies within kNearSideSigmas of their spread along each axis; fewer than kNearSideRemovedShare of them are
/// removed; and its gap to the nearest is at most kInsideVolumeGapRatio times the median of their spacings, to the
/// nearest kept one at most kNearSideKeptGapRatio times. A canopy's front leaves, hit by one to three rays, lie so.
/// A mixed pixel has the nearer surface of its depth edge on an adjacent ray; dust and sky returns lie farther
/// from the rest than its spacing, a blob's points nearer to one another than to anything kept. Chosen on facade
/// fine 1 (a seen run) with a numpy model of the rule after stage 1, and checked on every terrestrial run of seeds
/// 2–6, with the true position and the estimated one: in that throwaway model it spared 486 surface points there
/// (471 of the canopy) and 70 outliers (36 mixed pixels among the leaves, 26 others, 8 dust). Measured
/// (benchmarks/RESULTS.md).
constexpr double kNearSideSteps = 3.0;
constexpr double kNearSideSigmas = 2.0;
constexpr double kNearSideRemovedShare = 0.4;
constexpr double kNearSideKeptGapRatio = 3.0;
/// A group of fewer than kMinAttachedGroup points that stands apart (the graph links a lone point to nothing
/// when it is none of its neighbours' nearest: one in a void of a random sampling, a coast point of a sparse
/// ocean, a far object's silhouette point, a leaf or two of a canopy) stays when half its points lie inside a
/// volume of kept points as a lone point must (within kInsideVolumeGapRatio of their spacings), or on the sheet of the first
/// k / kSurroundingsRankDivisor points kept by their density among their k nearest outside the group
/// (detail::onDenseSurface: flat within kDenseSurfaceFlatness, or curved, the point within kDenseSurfaceSigmas of
/// their spread plus kDenseSurfaceSlack of their largest spacing off it): a sparser part of that surface. A blob of
/// birds, a stray or dust lies off the sheet below or behind it. Without a scanner position, mixed pixels that
/// lie on the veil of other mixed pixels stay too (26–39 on street fine and medium 1 and facade medium 1, a
/// throwaway count); with it (given or estimated) the veil test removes them anyway. Measured with the
/// benchmarks (benchmarks/RESULTS.md).
/// Under DensityScale::Surroundings, a point that its density keeps is removed as lying among strays when at least
/// kStrayCompanyShare of its k neighbours are removed by their density (pro ≥ δ, not on a line), it and its
/// kGraphNeighbors nearest fill a volume (surface variation at least kStrayCompanyVariation) and it lies on no
/// line (kLineNeighbors): sparse outliers far from every surface have only one another around them, as sparse
/// as themselves, and so do the blobs among them. A surface, a scan row, a wire or a canopy has its own kept
/// points around it; a small or far object's few points, a small component on a line or a sheet of the neighbour
/// graph with links whatever the density (the small-group test links kept points only), are spared: seen among sky returns and mixed pixels, a 20-point
/// bunny at 35 m went (objects coarse 2, 4, 6, 8). With min_component_size 0 the test is off, as the graph is. Chosen on the labelled benchmark and on nine scanner runs already seen (the tuning runs,
/// facade medium 1, street coarse 1, facade fine 4, objects coarse 1, airborne medium 1) with the reference:
/// a share of 0.2 removed canopy leaves, the surface variation over all k neighbours (a wire's are the mixed
/// pixels behind it) removed wire points; the result in benchmarks/RESULTS.md.
constexpr double kStrayCompanyShare = 0.3;
constexpr double kStrayCompanyVariation = 0.05;
/// The test runs in kStrayCompanyRounds rounds, the second counting the points the first found among strays as
/// removed: far from any surface, strays are one another's surroundings and score as an evenly sampled volume, so
/// only those near a surface go by their density, and each round reaches about one stray spacing farther (core test
/// StraysAboveTheSurfaceGoRoundByRound). A canopy or a surface keeps its own points around it, where the rounds stop.
/// Each round also reads one neighbourhood farther, which tiled runs pay for: on a tile of the tiled benchmark's
/// survey (benchmarks/tiled.py --tiles 9 --profile-tile 4, one thread) the late windows of its strays took 3.6–4.2 s (two runs) with
/// two rounds (4.9 s with one, before a verdict's exactness was read from whether unknown neighbours could change it),
/// 254 s with three and 527 s with eight, which removed 68–74 % of the survey's strays 20 m or more up, not 1–2 % (two rounds)
/// (benchmarks/survey_strays.py; chosen on a quarter-density sample of that survey and scanner runs already seen).
constexpr int kStrayCompanyRounds = 2;
/// Under DensityScale::Surroundings the automatic δ is fixed: 1 − exp(−kSurroundingsRatio), reached by
/// a point whose nearest neighbours lie this many surrounding spacings away.
constexpr double kSurroundingsRatio = 4.0;

/// Parameters of stage 1 (local density, Eq 1–4, and the detached-component graph).
struct DensityParams {
    int k_neighbors = 50;  ///< k, the point itself excluded
    DensityScale density_scale = DensityScale::Surroundings;
    /// A connected component of the neighbour graph other than the largest is detached (all its
    /// points outliers) when it has fewer points than this; 0 turns the component test off.
    int min_component_size = 30;
    /// The scanner position, used when use_viewpoint is set: a point whose nearest neighbours lie, on
    /// average, more than kVeilRatio angular steps (kVeilSheetRatio on a sheet along its line of sight)
    /// nearer or farther along the line of sight is removed as a veil point (mixed pixels at depth edges,
    /// dust, sky returns); kVeilUncontinuedRatio steps where no adjacent ray continues it (kVeilContinuationSteps).
    /// For one terrestrial station;
    /// not for airborne or merged scans.
    bool use_viewpoint = false;
    std::array<double, 3> viewpoint{};
    /// Without use_viewpoint: estimate the station from the sampling (kViewpointSamplePoints) and, where one
    /// station explains it, judge veil points from there. Off in a window of a larger cloud.
    bool estimate_viewpoint = true;
    int num_threads = 0;  ///< 0: OpenMP's default
};

/// The neighbour graph links two points that their density keeps (pro below the δ, or kept as a structure) when
/// each is among the other's kGraphNeighbors nearest (or k, if smaller) and their distance is at most
/// kGraphLinkFactor times the smaller of their spacings (distance to the kGraphNeighbors-th neighbour); coincident
/// ones are always linked. A point its density removes links to none: linked, uniform strays form one part larger
/// than min_component_size, and a blob of a few points among them joined it and stayed (on the labelled
/// benchmark's box ×10, one such part held 597 strays and 45 blob points; the small-group test now takes those).
/// Only the small groups that the among-strays test spares (on a line or a sheet) are read on the graph of all
/// points. Chosen on the labelled benchmark (reference, F1 0.961 → 0.974) and on the scanner runs of seeds 1 and
/// 2 and facade fine 3 (already seen; every one's F1 rose or stayed, a 9 m bunny lost 3 points more: the points of
/// its silhouette its density removes no longer bridge the rest); the earlier attempt (the seventeenth session)
/// lost canopy leaves in groups of 1–3, which the inside-a-volume test now keeps (see kInsideVolumeGapRatio).
constexpr int kGraphNeighbors = 8;
constexpr double kGraphLinkFactor = 2.0;
/// A small group that stands apart and fills a volume is still part of the scene when it lies near a
/// kept part for the sampling on both sides: one of its points within kGroupAttachFactor times the
/// smaller of its and its nearest outside point's spacings (as the graph's links measure them) of that
/// point. Its links miss the rest only because each side's nearest neighbours are its own, as with a
/// tree crown over the ground seen from the air or a crown's leaves seen apart from the rest of it;
/// birds and blobs in free air lie tens of their spacings from anything. Groups of at least
/// kMinSeekingGroup points attach, to parts of at least kMinAttachedGroup, directly or through other such
/// groups (the strays around a blob are no part to attach to; a lone point has no spacing of its own, its
/// spacing is the gap to the rest: a lone stray by a surface is judged by its density). On the scanner
/// benchmark (benchmarks/RESULTS.md) 2 keeps some of the airborne crowns, 3 and 4 all of them and the same
/// blobs; 4 also the last of the 20–28 point crowns of the real airborne tile b9_training (3.2). Pairs and
/// triples attach too: the tips of a far object's ears, its silhouette's last scan rows (on the fresh scanner
/// runs of seeds 7–9, 2.6 % of a bunny at 55 m went so, 2.5 % of a canopy); lone points attaching saved no
/// more object and cost 0.01–0.03 of F1 from the air.
constexpr double kGroupAttachFactor = 4.0;
constexpr int kMinAttachedGroup = 4;
constexpr int kMinSeekingGroup = 2;
/// The part a group attaches to is sampled about as densely as the group, or more: the outside point's
/// spacing is at most kAttachedSpacingRatio times the group point's. A crown's ground measured 0.3–1.3
/// times the crown's spacing; the sparse outliers around a blob, which the blob makes look dense, 2–4 times
/// the blob's (the labelled benchmark's boxes with density falling ×10 and ×30). A part kept anyway (at
/// least min_component_size points, or the largest) takes a group however much sparser it is: a far object stands on its ground's last
/// scan rows, each row its own part and 2–3 times sparser than the object across (street coarse 15's bunny at 55 m,
/// 22 points, went; the row it stood on had 171 points and 2.6 times its spacing).
constexpr double kAttachedSpacingRatio = 1.5;
/// A group's point looks past strays for the part it attaches to: the first of its kAttachOutsideCandidates
/// nearest outside points that its density keeps and that lies in a part of kMinAttachedGroup points or more
/// (within kGroupAttachFactor of it) is the one judged. Seen from
/// the air, the mixed pixels between a crown's edge and the ground lie nearer to the crown than the ground
/// does (airborne fine, seed 9: all 22 points of the crown lost when only the nearest outside point counted).
constexpr int kAttachOutsideCandidates = 8;

/// Parameters of stage 2 (local plane projection, Eq 5–7, with quadrics over the planes by default).
struct PlaneParams {
    int k_neighbors = 10;  ///< k, the point itself excluded
    /// A point moves only where its neighbourhood is smooth: its surface variation (with fit_quadrics the
    /// quadric's residual variance over the covariance's trace λ0 + λ1 + λ2, else the plane's λ0 over it)
    /// at most the guard (at edges and corners the fit would round the shape off). The guard is this bound,
    /// in (0, 1], raised to noise_guard_factor × the cloud's median surface variation: the noise decides it
    /// on any scan, the bound only on clouds with almost none. 1 (1/3 or more) lets every point through, as
    /// in the paper; 0.02 was the bound for planes alone, which curvature lifts.
    double max_surface_variation = 0.002;
    /// ≥ 0; 0 keeps the guard at max_surface_variation whatever the noise. 3: a point moves where its
    /// neighbourhood fits its surface no worse than three times the cloud's median does.
    double noise_guard_factor = 3.0;
    /// ≥ 0. With fit_quadrics, a point whose surface is a quadric also fails the guard where its plane's surface
    /// variation exceeds this many times the median of those planes over the cloud, and max_surface_variation (the
    /// plane guard): at low noise a
    /// quadric over ten neighbours bends round a sharp edge well enough to pass, and moved the samples on the edge
    /// 4–11 σ off it (benchmarks/stage2.py's plate), where no plane fits. Chosen there with a throwaway numpy model on
    /// the clouds of seed 11 (3, 4, 5, 7, 10, 20, 40): 5 is the largest that kept the plate's edge samples at noise
    /// 0.05 and 0.1 no farther from the true surface than before, moving the attached outliers' medians by at most
    /// 0.02 σ; 3 kept up to 47 attached outliers on the airplane and cow. Seed 12 was held out. 0: the quadric's guard
    /// alone (the default before it).
    double plane_guard_factor = 5.0;
    /// ≥ 1. Each point's plane is the flattest (lowest λ0 / (λ0 + λ1 + λ2)) of those fitted to its k, 2k, …,
    /// plane_scales × k nearest neighbours: on flat, noisy patches the larger neighbourhood averages the
    /// noise away, near edges, thin parts and curved detail the smaller one fits. 1: k only, as in the paper.
    int plane_scales = 3;
    /// ≥ 0. A point moves only when it lies farther from its plane (and with fit_quadrics its quadric) than
    /// this many of the neighbours' own deviations from it (residual standard deviations; for planes alone
    /// the square root of the smallest eigenvalue): a point already within the surface's noise stays where
    /// the scanner put it. 0 moves every point the guard lets through.
    double min_deviation_sigmas = 2.0;
    /// On the chosen plane's neighbours (at least 7), also fit a quadric height field over the plane: a point
    /// moves onto the quadric, along the plane's normal, when it lies off both plane and quadric (each
    /// residual over its degrees of freedom, m − 3 and m − 6), and the guard reads the quadric's residual,
    /// which curvature does not inflate: attached outliers come back on curved, detailed surfaces at every
    /// noise level without the projection bending the inliers onto chords. Where the neighbours' footprints
    /// do not determine a quadric the plane decides alone. false: planes alone (Eq 5–7).
    bool fit_quadrics = true;
    /// A point whose own surface fails the guard gets a second look: when its neighbours, split along its nearest
    /// neighbour's normal, form two parallel sheets and it lies in neither (the faces of a thin part, and an attached
    /// outlier pushed into it, which neither face's fit saw), it moves onto the nearer sheet's plane if it lies off
    /// it by more than min_deviation_sigmas of the sheet's σ (detail::ontoNearerSheet). Points at edges, with no such
    /// gap among their neighbours' heights, stay. And a point its own fit moves, when that fit crosses both faces of
    /// a thin part around it (a plate thinner than its spacing has both in every neighbourhood; two parallel planes,
    /// outliers between them set aside), stays on the nearer face or moves onto it (detail::ontoThinPartFace).
    /// false: neither look, as in the paper.
    bool thin_parts = true;
    /// A point its own fit leaves in place (within min_deviation_sigmas of its surface) is also checked against
    /// its k nearest neighbours' surfaces, those at least as smooth as its own that reach over its footprint: when
    /// most of at least three have it three to twenty of their residual σ off, it moves onto the nearest of those
    /// (detail::ontoNeighbourSurfaces): attached outliers in small groups, which pull each member's own fit onto
    /// themselves; farther off, it is on a surface of its own (a frame, a ledge) and stays. The guard still decides
    /// by the point's own surface. false: only the point's own fit decides.
    bool neighbour_surfaces = true;
    int num_threads = 0;  ///< 0: OpenMP's default
};

}  // namespace pco
