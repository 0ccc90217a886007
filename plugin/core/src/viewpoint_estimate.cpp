// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "pco/viewpoint_estimate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "detail.h"

namespace pco {

namespace {

constexpr int kLinearIterations = 20;
constexpr int kFitIterations = 30;
// A station farther than this many of the sample's diagonals from its centre explains nothing: the gaps do
// not grow with any position near the cloud (an airborne pass, a cloud sampled evenly).
constexpr double kMaxStationDistance = 10.0;

struct Sample {
    std::vector<Eigen::Vector3d> offset;  // from the centre
    std::vector<double> log_gap;
    std::vector<double> gap_sq;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double diagonal = 0.0;
};

Sample usable(PointsView points, const double* nearest_gap) {
    Sample sample;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    std::vector<Eigen::Vector3d> kept;
    for (std::size_t i = 0; i < points.size; ++i) {
        if (!(nearest_gap[i] > 0.0) || !std::isfinite(nearest_gap[i])) continue;
        const Eigen::Map<const Eigen::Vector3d> p(points.point(i));
        kept.push_back(p);
        sample.log_gap.push_back(std::log(nearest_gap[i]));
        sample.gap_sq.push_back(nearest_gap[i] * nearest_gap[i]);
        sample.centre += p;
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    if (kept.empty()) return sample;
    sample.centre /= static_cast<double>(kept.size());
    sample.diagonal = (hi - lo).norm();
    for (const Eigen::Vector3d& p : kept) sample.offset.push_back(p - sample.centre);
    return sample;
}

/// The start: ‖q − c‖² = α gap² is linear in (α, c, ‖c‖²) as ‖q‖² = α gap² + 2 q·c + β; each row is divided by
/// its gap² (ranges grow with the gaps) and reweighted by Huber's rule on its residual's robust scale.
/// Returns false where α is not positive (the gaps do not grow with distance from any point).
bool linearStart(const Sample& s, Eigen::Vector3d& station) {
    using Vector5d = Eigen::Matrix<double, 5, 1>;
    const auto row = [&s](std::size_t i) {  // (α, c, β) ↦ α gap² + 2 q·c + β
        Vector5d out;
        out << s.gap_sq[i], 2.0 * s.offset[i], 1.0;
        return out;
    };
    const std::size_t m = s.offset.size();
    std::vector<double> weight(m, 1.0), residual(m);
    Vector5d solution = Vector5d::Zero();
    for (int iteration = 0; iteration < kLinearIterations; ++iteration) {
        Eigen::Matrix<double, 5, 5> normal = Eigen::Matrix<double, 5, 5>::Zero();
        Vector5d rhs = Vector5d::Zero();
        for (std::size_t i = 0; i < m; ++i) {
            const double scale = 1.0 / s.gap_sq[i];
            const Vector5d scaled = row(i) * scale;
            normal.noalias() += weight[i] * scaled * scaled.transpose();
            rhs.noalias() += weight[i] * s.offset[i].squaredNorm() * scale * scaled;
        }
        const Eigen::LDLT<Eigen::Matrix<double, 5, 5>> solver(normal);
        if (solver.info() != Eigen::Success || !solver.isPositive()) return false;
        solution = solver.solve(rhs);
        for (std::size_t i = 0; i < m; ++i)
            residual[i] = std::abs(row(i).dot(solution) - s.offset[i].squaredNorm()) / s.gap_sq[i];
        std::vector<double> copy(residual);
        const double robust_scale = detail::kMadToSigma * detail::medianOf(copy);
        for (std::size_t i = 0; i < m; ++i)
            weight[i] = robust_scale > 0.0 ? 1.0 / std::max(1.0, residual[i] / robust_scale) : 1.0;
    }
    station = solution.segment<3>(1);
    return solution(0) > 0.0 && station.allFinite();
}

/// log gap − log ‖q − c‖ for every sample point: log Δ plus the misfit.
std::vector<double> logResiduals(const Sample& s, const Eigen::Vector3d& station) {
    std::vector<double> e(s.offset.size());
    for (std::size_t i = 0; i < e.size(); ++i) e[i] = s.log_gap[i] - std::log((s.offset[i] - station).norm());
    return e;
}

/// Gauss–Newton on the log residuals, Huber-weighted at kViewpointMaxSpread. Returns false if it diverged.
bool refine(const Sample& s, Eigen::Vector3d& station) {
    std::vector<double> e = logResiduals(s, station);
    double log_step = detail::medianOf(e);
    for (int iteration = 0; iteration < kFitIterations; ++iteration) {
        Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
        Eigen::Vector4d gradient = Eigen::Vector4d::Zero();
        for (std::size_t i = 0; i < s.offset.size(); ++i) {
            const Eigen::Vector3d v = s.offset[i] - station;
            const double range_sq = v.squaredNorm();
            if (!(range_sq > 0.0)) continue;
            const double residual = s.log_gap[i] - log_step - 0.5 * std::log(range_sq);
            const double weight = 1.0 / std::max(1.0, std::abs(residual) / kViewpointMaxSpread);
            Eigen::Vector4d jacobian;
            jacobian << v / range_sq, -1.0;
            normal.noalias() += weight * jacobian * jacobian.transpose();
            gradient.noalias() += weight * residual * jacobian;
        }
        const Eigen::LDLT<Eigen::Matrix4d> solver(normal);
        if (solver.info() != Eigen::Success) return false;
        const Eigen::Vector4d step = -solver.solve(gradient);
        if (!step.allFinite()) return false;
        station += step.head<3>();
        log_step += step(3);
        if (station.norm() > kMaxStationDistance * s.diagonal) return false;
        if (step.head<3>().norm() < 1e-9 * s.diagonal) break;
    }
    return true;
}

/// Median absolute deviation of the log residuals around their median.
double spreadAt(const Sample& s, const Eigen::Vector3d& station) {
    std::vector<double> e = logResiduals(s, station);
    const double center = detail::medianOf(e);
    for (double& value : e) value = std::abs(value - center);
    return detail::medianOf(e);
}

}  // namespace

ViewpointEstimate estimateViewpoint(PointsView points, const double* nearest_gap, int num_threads) {
    ViewpointEstimate out;
    const Sample sample = usable(points, nearest_gap);
    if (sample.offset.size() < static_cast<std::size_t>(kViewpointMinFitPoints) || !(sample.diagonal > 0.0)) return out;
    // The fit has local minima where few ranges place the station (two walls seen head-on): it starts from the
    // linear solution, the centre and a diagonal away from it along each axis, and keeps the flattest residuals.
    std::vector<Eigen::Vector3d> starts;
    Eigen::Vector3d linear;
    if (linearStart(sample, linear) && linear.norm() <= kMaxStationDistance * sample.diagonal) starts.push_back(linear);
    starts.push_back(Eigen::Vector3d::Zero());
    for (int axis = 0; axis < 3; ++axis)
        for (double sign : {-1.0, 1.0}) starts.push_back(sign * sample.diagonal * Eigen::Vector3d::Unit(axis));
    std::vector<Eigen::Vector3d> stations(starts);
    std::vector<double> spreads(starts.size(), std::numeric_limits<double>::infinity());
    // Each start on its own thread; the first of the smallest spreads wins whatever the thread count.
#pragma omp parallel for schedule(dynamic) num_threads(detail::threadCount(num_threads))
    for (int i = 0; i < static_cast<int>(starts.size()); ++i)
        if (refine(sample, stations[i])) spreads[i] = spreadAt(sample, stations[i]);
    Eigen::Vector3d best = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < starts.size(); ++i)
        if (spreads[i] < out.spread) {
            out.spread = spreads[i];
            best = stations[i];
        }
    if (!std::isfinite(out.spread)) return out;
    std::vector<double> ranges(sample.offset.size());
    for (std::size_t i = 0; i < ranges.size(); ++i) ranges[i] = (sample.offset[i] - best).norm();
    std::sort(ranges.begin(), ranges.end());
    const std::size_t last = ranges.size() - 1;
    const double low = ranges[static_cast<std::size_t>(0.1 * last)];
    out.range_ratio = low > 0.0 ? ranges[static_cast<std::size_t>(0.9 * last)] / low : 0.0;
    const Eigen::Vector3d position = best + sample.centre;
    out.position = {position.x(), position.y(), position.z()};
    out.found = out.spread <= kViewpointMaxSpread && out.range_ratio >= kViewpointMinRangeRatio;
    return out;
}

}  // namespace pco
