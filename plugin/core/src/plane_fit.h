// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Stage 2 (private): the per-point plane fit (Eq 5), the move onto it (Eq 6–7) and the rule that
// decides which points move, shared by the standalone and the two-stage passes.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "pco/types.h"

namespace pco {
namespace detail {

// Below this ratio of the middle to the largest eigenvalue the neighbourhood is a line or a
// point, and the plane through it is undefined: a patch a thousand times longer than wide. (On an
// exact line the closed-form eigensolver leaves the two zero eigenvalues up to about 1e-8 of the
// largest, so a smaller bound would let rounding pick a plane.)
constexpr double kMinPlanarity = 1e-6;

/// Throws std::invalid_argument unless max_surface_variation is in (0, 1], noise_guard_factor,
/// plane_guard_factor and min_deviation_sigmas finite and ≥ 0, and plane_scales ≥ 1.
void requirePlaneGuards(const char* function, const PlaneParams& params);

/// The neighbours stage 2 reads per point in a cloud of \p n: k × plane_scales, at most n − 1 (in 64 bits,
/// so that parameters not yet checked cannot overflow).
inline int planeNeighbours(const PlaneParams& params, std::size_t n) {
    const long long wanted = static_cast<long long>(std::max(params.k_neighbors, 1)) * std::max(params.plane_scales, 1);
    return static_cast<int>(std::min<long long>(wanted, n > 0 ? static_cast<long long>(n - 1) : 0));
}

/// The PCA plane of a point's neighbours (Eq 5), relative to the point.
struct LocalPlane {
    Eigen::Vector3d centroid_offset;  ///< p̄ − p
    Eigen::Vector3d normal;           ///< the eigenvector of the smallest eigenvalue
    Eigen::Vector3d eigenvalues;      ///< of the covariance, ascending
};

/// The PCA planes (Eq 5) of a growing run of point \p i's neighbours, from running sums of their offsets
/// from p + \p origin (near their centroid, so that the sums do not cancel; relative to p, so that
/// georeferenced offsets do not eat the precision).
class PlaneSums {
public:
    PlaneSums(PointsView points, std::size_t i, const Eigen::Vector3d& origin)
        : points_(points), p_(points.point(i)), origin_(origin) {}

    void add(std::uint32_t neighbour) {
        const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(points_.point(neighbour)) - p_ - origin_;
        sum_ += d;
        outer_.noalias() += d * d.transpose();
        ++count_;
    }
    int count() const { return count_; }

    /// The plane of the neighbours added so far (at least one).
    LocalPlane plane(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver) const {
        const Eigen::Vector3d mean = sum_ / count_;
        solver.computeDirect(outer_ / count_ - mean * mean.transpose());
        return {origin_ + mean, solver.eigenvectors().col(0), solver.eigenvalues()};
    }

private:
    PointsView points_;
    Eigen::Map<const Eigen::Vector3d> p_;
    Eigen::Vector3d origin_;
    Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer_ = Eigen::Matrix3d::Zero();
    int count_ = 0;
};

/// p̄ − p for the first \p count neighbours of point \p i.
inline Eigen::Vector3d centroidOffset(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count) {
    const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j = 0; j < count; ++j) mean += Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - p;
    return mean / count;
}

/// The plane of the \p count neighbours of point \p i of \p points.
inline LocalPlane fitLocalPlane(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                                Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver) {
    PlaneSums sums(points, i, centroidOffset(points, i, neighbors, count));
    for (int j = 0; j < count; ++j) sums.add(neighbors[j]);
    return sums.plane(solver);
}

/// λ0 / (λ0 + λ1 + λ2), or NaN where the plane is undefined (a line or a single point): such a
/// point stays put whatever the guard.
inline double surfaceVariation(const LocalPlane& plane) {
    const Eigen::Vector3d& eigenvalues = plane.eigenvalues;
    if (!(eigenvalues(1) > kMinPlanarity * eigenvalues(2))) return std::numeric_limits<double>::quiet_NaN();
    return eigenvalues(0) / eigenvalues.sum();
}

/// Eq 6–7: point \p p moved onto \p plane, into \p out.
inline void projectOntoPlane(const double* p, const LocalPlane& plane, double* out) {
    const double deviation = (-plane.centroid_offset).dot(plane.normal);  // (p − p̄)·n, Eq 6
    Eigen::Map<Eigen::Vector3d> moved(out);
    moved = Eigen::Map<const Eigen::Vector3d>(p) - deviation * plane.normal;  // Eq 7
}

/// The height field h(u, v) = c0 + c1 u + c2 v + c3 u² + c4 uv + c5 v² over a plane's tangent axes.
constexpr int kQuadricTerms = 6;

/// Below this ratio of the smallest to the largest pivot of the (tangent coordinates scaled to the
/// neighbours' spread) normal equations, the neighbours' footprints do not determine a quadric
/// (duplicates, footprints on two lines): the plane decides.
constexpr double kMinQuadricPivot = 1e-10;

/// How far outside its neighbours' heights, in their span, the quadric may pass the point's footprint.
constexpr double kQuadricReachSpans = 2.0;

/// A quadric height field least-squares fitted to a point's neighbours in the frame of their plane: the
/// point's height above it, along the plane's normal, and the neighbours' residual variance about it
/// (over count − 6 degrees of freedom); not \p defined where the footprints do not determine one, or
/// where the quadric passes the point's footprint farther outside the neighbours' heights than
/// kQuadricReachSpans of their span (it extrapolates: on nearly degenerate footprints it could send a
/// point far away; a cap's apex, just above its neighbours, stays).
struct QuadricFit {
    bool defined = false;
    double deviation = 0.0;
    double residual_variance = 0.0;
    /// c0 … c5 over the tangent axes of quadricAxes (plane's normal, neighbours' spread).
    Eigen::Matrix<double, 6, 1> coefficients = Eigen::Matrix<double, 6, 1>::Zero();
};

/// The tangent axes a quadric over a plane of normal \p normal is fitted on, scaled by 1 / \p spread (the
/// neighbours' √(λ1 + λ2)).
inline std::pair<Eigen::Vector3d, Eigen::Vector3d> quadricAxes(const Eigen::Vector3d& normal, double spread) {
    const Eigen::Vector3d tangent = normal.unitOrthogonal();
    return {tangent / spread, normal.cross(tangent) / spread};
}

/// The quadric's height at tangent coordinates (u, v).
inline double quadricHeight(const Eigen::Matrix<double, 6, 1>& c, double u, double v) {
    return c(0) + c(1) * u + c(2) * v + c(3) * u * u + c(4) * u * v + c(5) * v * v;
}

/// The quadric of point \p i's first \p count (> 6) \p neighbors over \p plane, their (defined) plane;
/// \p reach_spans replaces kQuadricReachSpans (infinity: any extrapolation).
inline QuadricFit fitQuadric(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                             const LocalPlane& plane, double reach_spans = kQuadricReachSpans) {
    const Eigen::Vector3d& normal = plane.normal;
    const double spread = std::sqrt(std::max(plane.eigenvalues(1) + plane.eigenvalues(2), 0.0));
    const std::pair<Eigen::Vector3d, Eigen::Vector3d> axes = quadricAxes(normal, spread);
    const Eigen::Vector3d& axis_u = axes.first;
    const Eigen::Vector3d& axis_v = axes.second;
    const Eigen::Vector3d origin = Eigen::Map<const Eigen::Vector3d>(points.point(i)) + plane.centroid_offset;
    // The normal equations from moments: Σ u^a v^b (a + b ≤ 4), Σ h u^a v^b (a + b ≤ 2) and Σ h².
    double uv[5][5] = {}, huv[3][3] = {}, height_sq = 0.0;
    double lowest = std::numeric_limits<double>::infinity(), highest = -lowest;
    for (int j = 0; j < count; ++j) {
        const Eigen::Vector3d offset = Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[j])) - origin;
        const double u = offset.dot(axis_u), v = offset.dot(axis_v), h = offset.dot(normal);
        const double pu[5] = {1.0, u, u * u, u * u * u, u * u * u * u};
        const double pv[5] = {1.0, v, v * v, v * v * v, v * v * v * v};
        for (int a = 0; a <= 4; ++a)
            for (int b = 0; a + b <= 4; ++b) uv[a][b] += pu[a] * pv[b];
        for (int a = 0; a <= 2; ++a)
            for (int b = 0; a + b <= 2; ++b) huv[a][b] += h * pu[a] * pv[b];
        height_sq += h * h;
        lowest = std::min(lowest, h);
        highest = std::max(highest, h);
    }
    // The terms 1, u, v, u², uv, v² as exponents of u and v.
    constexpr int kPowerU[kQuadricTerms] = {0, 1, 0, 2, 1, 0};
    constexpr int kPowerV[kQuadricTerms] = {0, 0, 1, 0, 1, 2};
    Eigen::Matrix<double, kQuadricTerms, kQuadricTerms> normal_matrix;
    Eigen::Matrix<double, kQuadricTerms, 1> rhs;
    for (int r = 0; r < kQuadricTerms; ++r) {
        rhs(r) = huv[kPowerU[r]][kPowerV[r]];
        for (int c = 0; c < kQuadricTerms; ++c) normal_matrix(r, c) = uv[kPowerU[r] + kPowerU[c]][kPowerV[r] + kPowerV[c]];
    }
    const Eigen::LDLT<Eigen::Matrix<double, kQuadricTerms, kQuadricTerms>> solver(normal_matrix);
    const auto pivots = solver.vectorD().cwiseAbs();
    QuadricFit fit;
    if (!(pivots.minCoeff() > kMinQuadricPivot * pivots.maxCoeff())) return fit;
    const Eigen::Matrix<double, kQuadricTerms, 1> coefficients = solver.solve(rhs);
    const Eigen::Vector3d point = -plane.centroid_offset;
    const double u = point.dot(axis_u), v = point.dot(axis_v);
    const double surface = quadricHeight(coefficients, u, v);
    if (std::isfinite(reach_spans)) {
        const double slack = reach_spans * (highest - lowest);
        if (!(surface >= lowest - slack && surface <= highest + slack)) return fit;
    }
    fit.defined = true;
    // Σ r² = Σ h² − cᵀ(Aᵀh) at the least-squares solution.
    fit.residual_variance = std::max(height_sq - coefficients.dot(rhs), 0.0) / (count - kQuadricTerms);
    fit.deviation = point.dot(normal) - surface;
    fit.coefficients = coefficients;
    return fit;
}

/// What the per-point half of stage 2 found: the surface variation the guard compares (the chosen
/// plane's, or its quadric's; NaN where no plane is defined), whether the point lies off its surface
/// by more than min_deviation_sigmas (off both plane and quadric where a quadric is fitted), and the chosen
/// plane's normal, along which a neighbour whose own surface fails the guard splits its neighbours (ontoNearerSheet).
/// The rest is the surface itself, for the neighbours that are checked against it (ontoNeighbourSurfaces).
struct PlaneFit {
    double variation = std::numeric_limits<double>::quiet_NaN();
    /// Where the surface is a quadric, the chosen plane's surface variation, which the plane guard compares (NaN
    /// elsewhere: the variation is the plane's).
    double plane_variation = std::numeric_limits<double>::quiet_NaN();
    bool off_plane = false;
    bool quadric = false;                                  ///< the surface is the quadric, else the plane
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
    Eigen::Vector3d centroid_offset = Eigen::Vector3d::Zero();  ///< p̄ − p
    double spread = 0.0;                                   ///< √(λ1 + λ2), the quadric's tangent scale
    double sigma_sq = 0.0;  ///< the neighbours' residual variance (the quadric's, else λ0 m / (m − 3))
    double reach_sq = 0.0;  ///< squared distance from the point to the farthest neighbour of the surface
    int neighbours = 0;     ///< how many of the point's sorted neighbours the surface is fitted to
    Eigen::Matrix<double, 6, 1> coefficients = Eigen::Matrix<double, 6, 1>::Zero();
};

/// Fits point \p i's planes on its first k, 2k, … plane_scales × k of \p count sorted \p neighbors
/// (the scales that \p count holds; at least k), keeps the flattest, with fit_quadrics fits the quadric
/// over it (fitQuadric), and when the point lies off its surface writes its projection to \p out (else
/// \p out is untouched): the per-point half of stage 2.
inline PlaneFit fitAndProject(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                              const PlaneParams& params, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>& solver,
                              double* out) {
    PlaneFit fit;
    LocalPlane best{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    const int k = params.k_neighbors;
    int best_count = 0;
    // One pass over the neighbours serves every scale.
    PlaneSums sums(points, i, centroidOffset(points, i, neighbors, std::min(k, count)));
    for (int scale = 1; scale <= params.plane_scales && (scale == 1 || scale * k <= count); ++scale) {
        while (sums.count() < std::min(scale * k, count)) sums.add(neighbors[sums.count()]);
        const LocalPlane plane = sums.plane(solver);
        const double variation = surfaceVariation(plane);
        if (!std::isnan(variation) && !(variation >= fit.variation)) {  // the first flattest
            fit.variation = variation;
            best = plane;
            best_count = sums.count();
        }
    }
    if (std::isnan(fit.variation)) return fit;
    fit.normal = best.normal;
    fit.centroid_offset = best.centroid_offset;
    fit.spread = std::sqrt(std::max(best.eigenvalues(1) + best.eigenvalues(2), 0.0));
    fit.neighbours = best_count;
    fit.reach_sq = (Eigen::Map<const Eigen::Vector3d>(points.point(neighbors[best_count - 1])) -
                    Eigen::Map<const Eigen::Vector3d>(points.point(i))).squaredNorm();
    const double plane_sigma_sq = std::max(best.eigenvalues(0), 0.0) * best_count / std::max(best_count - 3, 1);
    fit.sigma_sq = plane_sigma_sq;
    const QuadricFit quadric = params.fit_quadrics && best_count > kQuadricTerms
                                   ? fitQuadric(points, i, neighbors, best_count, best) : QuadricFit{};
    if (quadric.defined) {
        const double deviation = std::abs(best.centroid_offset.dot(best.normal));
        const double sigmas_sq = params.min_deviation_sigmas * params.min_deviation_sigmas;
        fit.plane_variation = fit.variation;
        fit.variation = quadric.residual_variance / best.eigenvalues.sum();
        fit.quadric = true;
        fit.coefficients = quadric.coefficients;
        fit.sigma_sq = quadric.residual_variance;
        fit.off_plane = deviation * deviation > sigmas_sq * plane_sigma_sq &&
                        quadric.deviation * quadric.deviation > sigmas_sq * quadric.residual_variance;
        if (fit.off_plane) {
            Eigen::Map<Eigen::Vector3d> moved(out);
            moved = Eigen::Map<const Eigen::Vector3d>(points.point(i)) - quadric.deviation * best.normal;
        }
        return fit;
    }
    const double deviation = std::abs(best.centroid_offset.dot(best.normal));
    fit.off_plane = deviation > params.min_deviation_sigmas * std::sqrt(std::max(best.eigenvalues(0), 0.0));
    if (fit.off_plane) projectOntoPlane(points.point(i), best, out);
    return fit;
}

// Thin parts: two sheets of a point's neighbours are the faces of one when the widest gap between their heights
// exceeds kSheetGapSpreads times the larger of their spreads (standard deviations of the heights), each holds at
// least kSheetMinPoints and kSheetMinShare of the neighbours, their planes' normals are at most 15° apart
// (kSheetMinCosine), and the point's footprint on the nearer lies within kSheetFootprintSpreads of its in-plane
// spread (√(λ1 + λ2)) from its centre: a point pushed into a thin part has both faces around it. Chosen on the
// stage-2 benchmark's plate (benchmarks/stage2.py) with a throwaway numpy model: gaps of 3–6 spreads and shares
// of 0.1–0.3 all brought the plate's attached outliers within 0.5–1.2 σ at noise 0.05–0.2 and moved none on the
// box, bunny or cow; the angle and the footprint on scanner-benchmark scans (facade medium 1, facade fine 1 and
// 6), where without them rails and scan rows (17–64° apart) and canopy leaves between two others (footprints
// 0.7–1.0 spreads off) moved 10–19 σ off their surfaces; the plate's moves had footprints of 0.02–0.61.
constexpr double kSheetGapSpreads = 4.0;
constexpr double kSheetMinShare = 0.2;
constexpr int kSheetMinPoints = 3;
constexpr double kSheetMinCosine = 0.966;
constexpr double kSheetFootprintSpreads = 0.5;

/// Stage 2's second look at a point whose own surface fails the guard. Its \p count sorted \p neighbors,
/// split by their heights along \p across (the normal of its nearest neighbour's plane: its own plane, fitted
/// across both faces of a thin part, has none to give) at their widest gap, may form two parallel sheets with
/// the point in neither (between them or beyond both) but over the nearer: the faces of a thin part, and the point
/// an attached outlier pushed into it, which neither face's fit saw. Then the point moves onto the nearer sheet's plane,
/// along its normal, when it lies off it by more than \p min_deviation_sigmas of the sheet's √λ0; a point of
/// either face, or at an edge (whose neighbours' heights leave no such gap), stays. \p heights is scratch.
/// Writes the move to \p out and returns true, or returns false and leaves \p out.
bool ontoNearerSheet(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count,
                     const Eigen::Vector3d& across, double min_deviation_sigmas,
                     std::vector<std::pair<double, std::uint32_t>>& heights, double* out);

// The faces of a thin part seen from a point its fit moves: its neighbours split in two by their heights along their
// plane's normal (the split with the least squared deviation from the two means, each side at least kSheetMinPoints and
// kSheetMinShare of them), fitted as two parallel planes (one normal, of both sides' pooled scatter), then each
// neighbour given to the nearer plane, or to neither when farther than kFacesTrimSpreads robust σ (of all the
// neighbours' distances to their nearer plane), until none changes (at most kFacesRefits times). They are the two faces
// when each side's own plane is within 15° of the other's (kSheetMinCosine) and the planes lie kFacesApartSigmas of
// their residual σ (√(λ0 m / (m − 4))) apart. They decide where the point's own fit crosses both (reads neighbours of
// each): a plate thinner than its sample spacing has both faces in every neighbourhood, and such fits move points of
// either face towards the middle.
// Chosen on benchmarks/stage2.py's clouds of seed 11 with a throwaway numpy model: at first (3, 4, 5 and 6 σ; refits 0
// and 3; the crossing by 0–3 neighbours of each face) each face its own plane and σ: the plate at 5 000 samples (0.9
// spacings thick, noise 0.1) brought its attached outliers from 1.80 to 0.92 σ and its inliers' p90 from 1.72 to
// 1.67 σ; at 4 σ and below the bunny's and cow's attached outliers came back less well, and without the crossing the
// thicker plate's (30 000 samples) inliers stayed noisier. An attached outlier or two between the faces tilted one face
// and widened its σ, so the faces looked closer than 5 σ: the parallel planes and the trim (0, 2.5, 3 and 4 spreads)
// took that plate to 0.72 σ and p90 1.65 (0.84 and 1.66 parallel only; 3 per-face trimmed planes brought the bunny at
// 5 000 samples and noise 0.3 from 1.42 to 1.54 σ). Held out: seed 12.
constexpr double kFacesApartSigmas = 5.0;
constexpr int kFacesRefits = 3;
constexpr double kFacesTrimSpreads = 3.0;

/// What a thin part's faces (see kFacesApartSigmas) make of a point its own fit moves.
enum class FacesLook {
    NoFaces,  ///< its neighbours are not two faces: its own fit decides
    Stays,    ///< it lies on the nearer face, within min_deviation_sigmas of its σ
    Moves,    ///< it lies off the nearer face: onto its plane, along its normal
};

/// One thread's buffers for ontoThinPartFace.
struct FacesScratch {
    std::vector<std::pair<double, std::uint32_t>> heights;  ///< (height, neighbour's rank)
    std::vector<std::uint8_t> side;      ///< by neighbour's rank: 0 on the lower face, 1 on the upper, 2 on neither
    std::vector<std::uint8_t> nearer;    ///< by neighbour's rank: the face it lies nearer
    std::vector<double> off;             ///< by neighbour's rank: its distance to that face
    std::vector<double> sorted_off;      ///< off, reordered for its median
    std::vector<std::uint32_t> members;  ///< one face's neighbours
};

/// Stage 2's look at the faces of a thin part around point \p i, over its \p count sorted \p neighbors, the first
/// \p fitted of which its own fit read; where there are faces, writes where the point goes to \p out (its own
/// position when it stays).
FacesLook ontoThinPartFace(PointsView points, std::size_t i, const std::uint32_t* neighbors, int count, int fitted,
                           double min_deviation_sigmas, FacesScratch& scratch, double* out);

// The neighbours' surfaces (PlaneParams::neighbour_surfaces): a point its own fit leaves in place moves when more than
// half of at least kNeighbourSurfaceMinVoters of its k nearest neighbours, each with a surface at least as smooth as
// its own that reaches over its footprint (duplicates of the point and surfaces without residual aside: hasResidual),
// have it more than kNeighbourSurfaceSigmas and at most kNeighbourSurfaceMaxSigmas of their residual σ off.
// Attached outliers come in small groups (stage 1 removes the lone ones), and a group pulls each member's own fit
// onto itself; the surface points around it, whose neighbourhoods do not reach the group, see it off. Chosen on
// benchmarks/stage2.py's clouds at noise 0.5 (airplane, bunny, box, bone and cow) and two scanner scans (facade
// medium 1 and fine 1) with a throwaway numpy model: 3 σ; neighbours of any smoothness moved a few canopy leaves
// and window-frame points 5–26 σ off their surfaces, those at least as smooth as the point 1–3 points up to 4 σ.
// A point that fits its own surface and lies farther than kNeighbourSurfaceMaxSigmas off its neighbours' is on a
// surface of its own (a frame, a ledge, a step), not pulled off theirs: such a vote counts against the move. Chosen
// on the clouds of seed 11 and the 15 scans of stage2.py (throwaway model: 12, 15, 20, 25, 30, 40 σ): at 20 σ, 155 of
// the 158 attached outliers it moved still move, and of the 52 surface points moved on the scans 5 do (3 of the 20
// left more than 1 σ farther from the true surface); held out: seed 12 and scans of seeds 10–12.
constexpr double kNeighbourSurfaceSigmas = 3.0;
constexpr double kNeighbourSurfaceMaxSigmas = 20.0;
constexpr int kNeighbourSurfaceMinVoters = 3;

/// The height of \p q above the surface \p fit of the point \p p (along its normal), and the squared distance of
/// q's footprint from the surface's centroid.
inline std::pair<double, double> heightAbove(const PlaneFit& fit, const double* p, const double* q) {
    const Eigen::Vector3d offset = Eigen::Map<const Eigen::Vector3d>(q) - Eigen::Map<const Eigen::Vector3d>(p) -
                                   fit.centroid_offset;
    const double h = offset.dot(fit.normal);
    double surface = 0.0;
    if (fit.quadric) {
        const std::pair<Eigen::Vector3d, Eigen::Vector3d> axes = quadricAxes(fit.normal, fit.spread);
        surface = quadricHeight(fit.coefficients, offset.dot(axes.first), offset.dot(axes.second));
    }
    return {h - surface, std::max(offset.squaredNorm() - h * h, 0.0)};
}

/// Whether a surface's residual σ is more than rounding: above a thousandth of its reach (kMinPlanarity in variance).
/// One fitted exactly (a quadric through neighbours on few distinct positions, as among duplicates) has none to judge
/// by, and its variation, zero but for rounding, cannot be compared.
inline bool hasResidual(const PlaneFit& fit) { return fit.sigma_sq > kMinPlanarity * fit.reach_sq; }

/// Stage 2's look at a point \p i of \p points whose own fit \p own leaves it in place, against the surfaces of
/// its first \p count sorted \p neighbors (their fits from \p fitOf(neighbour), nullptr where none is known):
/// where most of those that vote (see kNeighbourSurfaceSigmas) have it off, but not far off, it moves, along the
/// nearest such neighbour's normal, onto its surface. Writes the move to \p out and returns true, or returns false.
template <class FitOf>
bool ontoNeighbourSurfaces(PointsView points, std::size_t i, const PlaneFit& own, const std::uint32_t* neighbors,
                           int count, FitOf&& fitOf, double* out) {
    if (!hasResidual(own)) return false;
    int voters = 0, off = 0;
    const PlaneFit* nearest_off = nullptr;
    double nearest_height = 0.0;
    const double* p = points.point(i);
    for (int j = 0; j < count; ++j) {
        const PlaneFit* fit = fitOf(neighbors[j]);
        if (!fit || !(fit->variation <= own.variation) || !hasResidual(*fit)) continue;  // NaN: no surface
        const double* q = points.point(neighbors[j]);
        if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2]) continue;  // a duplicate of the point has its own surface
        const std::pair<double, double> above = heightAbove(*fit, q, p);
        const double height = above.first;
        if (!(above.second <= fit->reach_sq)) continue;  // the point's footprint lies beyond the surface's reach
        ++voters;
        const double height_sq = height * height;
        if (!(height_sq > kNeighbourSurfaceSigmas * kNeighbourSurfaceSigmas * fit->sigma_sq &&
              height_sq <= kNeighbourSurfaceMaxSigmas * kNeighbourSurfaceMaxSigmas * fit->sigma_sq))
            continue;
        ++off;
        if (!nearest_off) {
            nearest_off = fit;
            nearest_height = height;
        }
    }
    if (voters < kNeighbourSurfaceMinVoters || 2 * off <= voters) return false;
    Eigen::Map<Eigen::Vector3d> moved(out);
    moved = Eigen::Map<const Eigen::Vector3d>(points.point(i)) - nearest_height * nearest_off->normal;
    return true;
}

/// The bounds stage 2's rule compares: on the surface's variation, and where it is a quadric on its plane's.
struct Guard {
    double surface = std::numeric_limits<double>::infinity();
    double plane = std::numeric_limits<double>::infinity();
};

/// Stage 2's rule, decided once every point's plane is known: a point keeps its move when its surface
/// variation is at most the guard, max(max_surface_variation, noise_guard_factor × the cloud's
/// median), so that the guard follows the scanner's noise as the automatic δ of stage 1 follows the
/// cloud, and where its surface is a quadric its plane's variation at most max(max_surface_variation,
/// plane_guard_factor × the median of those; none with 0): on an exact plane both medians are rounding, and the bound
/// holds the guards above it. A new rule replaces guardFor() and failsGuard().
Guard guardFor(const PlaneParams& params, const std::vector<PlaneFit>& fits);

/// Whether \p fit fails \p guard (false where no plane is defined: such a point stays whatever the guard).
inline bool failsGuard(const Guard& guard, const PlaneFit& fit) {
    return fit.variation > guard.surface || fit.plane_variation > guard.plane;  // false for NaN
}

/// A row number that marks a point without a row (a removed point, among the kept points' rows).
constexpr std::uint32_t kNoRow = std::numeric_limits<std::uint32_t>::max();

/// Puts back every point without a plane or failing \p guard: fit i's point is row \p source[i] of
/// \p original and row \p target[i] of \p moved (kNoRow: a point with no row there, skipped); returns how many
/// points keep a move (off their surface and within the guard).
std::size_t applyGuard(const Guard& guard, const std::vector<PlaneFit>& fits, const double* original, double* moved,
                       const std::uint32_t* source, const std::uint32_t* target);

}  // namespace detail
}  // namespace pco

