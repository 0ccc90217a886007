// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Seeded clouds shared by the core tests.
#pragma once

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "pco/types.h"

namespace pco_test {

/// n points uniform on the unit square z = 0, plus Gaussian noise of \p sigma along z.
inline std::vector<double> noisyPlane(std::size_t n, double sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> g(0.0, sigma > 0 ? sigma : 1.0);
    std::vector<double> xyz;
    for (std::size_t i = 0; i < n; ++i) {
        xyz.push_back(u(rng));
        xyz.push_back(u(rng));
        xyz.push_back(sigma > 0 ? g(rng) : 0.0);
    }
    return xyz;
}

/// n points uniform on the unit sphere, with Gaussian radial noise of \p sigma: a closed surface
/// with no boundary, whose every point sees the same density.
inline std::vector<double> noisySphere(std::size_t n, double sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<double> xyz;
    for (std::size_t i = 0; i < n; ++i) {
        double v[3] = {g(rng), g(rng), g(rng)};
        const double r = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        const double radius = 1.0 + sigma * g(rng);
        for (double c : v) xyz.push_back(c / r * radius);
    }
    return xyz;
}

inline void append(std::vector<double>& xyz, double x, double y, double z) {
    xyz.push_back(x);
    xyz.push_back(y);
    xyz.push_back(z);
}

inline pco::PointsView view(const std::vector<double>& xyz) { return {xyz.data(), xyz.size() / 3}; }

/// Appends a crown: 25 points uniform in a ball of radius 0.2 around \p centre, drawn from \p rng through \p g
/// (standard normal) and \p u (uniform in [0, 1)).
inline void appendCrown(std::vector<double>& xyz, const std::array<double, 3>& centre, std::mt19937& rng,
                        std::normal_distribution<double>& g, std::uniform_real_distribution<double>& u) {
    for (int p = 0; p < 25; ++p) {
        double v[3] = {g(rng), g(rng), g(rng)};
        const double scale = 0.2 * std::cbrt(u(rng)) / std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        append(xyz, centre[0] + scale * v[0], centre[1] + scale * v[1], centre[2] + scale * v[2]);
    }
}

/// A jittered ground grid (points 0–1599, 0.1 apart over [0, 3.9]²) under a ball of 25 points 0.2 above it
/// (1600–1624, at x = y = 1), a second ball by the first but too high over the ground on its own (1625–1649)
/// and a like blob 2 up in the air (1650–1674): small groups that stand apart and fill a volume.
inline std::vector<double> groundWithCrowns() {
    std::mt19937 rng(21);
    std::normal_distribution<double> jitter(0.0, 0.01), g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> xyz;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) append(xyz, 0.1 * i + jitter(rng), 0.1 * j + jitter(rng), jitter(rng));
    for (const auto& centre : {std::array<double, 3>{1.0, 1.0, 0.45}, std::array<double, 3>{1.0, 1.6, 0.85},
                               std::array<double, 3>{3.0, 3.0, 2.0}})
        appendCrown(xyz, centre, rng, g, u);
    return xyz;
}

/// groundWithCrowns' ground (points 0–1599) and, 2 past its edge, a far scan row (40 × 2 points 0.4 apart from
/// x = 6, 1600–1679; its own component), with a ball of 25 points 0.2 above its start (1680–1704): a far object
/// over the ground it stands on, sampled more sparsely than the object by more than kAttachedSpacingRatio.
inline std::vector<double> crownOverASparseRow() {
    std::vector<double> xyz = groundWithCrowns();
    xyz.resize(3 * 1600);
    std::mt19937 rng(27);
    std::normal_distribution<double> jitter(0.0, 0.01), g(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 2; ++j) append(xyz, 6.0 + 0.4 * i + jitter(rng), 0.4 * j + jitter(rng), jitter(rng));
    appendCrown(xyz, {6.4, 0.2, 0.45}, rng, g, u);
    return xyz;
}

/// The angular step of stationScan, 0.2°.
constexpr double kStationStep = 0.2 * 3.14159265358979 / 180;

/// One station at \p station, kStationStep apart in azimuth and elevation: a wall 10 ahead (+x), a panel 5
/// ahead in front of part of it, the ground 1.5 down at grazing angles out to 10, from the rays \p lowest_row
/// steps down on (−40: 9.8, −150: 2.6), and 20 mixed pixels on the panel's edge rays, between the panel
/// and the wall (1 in \p is_veil, if given).
inline std::vector<double> stationScan(const std::array<double, 3>& station, std::vector<double>* is_veil = nullptr,
                                       int lowest_row = -40) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.2, 0.8);
    std::vector<double> xyz;
    for (int i = -60; i <= 60; ++i) {
        for (int j = lowest_row; j <= 25; ++j) {
            const double az = i * kStationStep, el = j * kStationStep;
            const double dx = std::cos(el) * std::cos(az), dy = std::cos(el) * std::sin(az), dz = std::sin(el);
            const bool on_panel = i >= 0 && i < 20 && j >= -5 && j < 15;
            const bool mixed = i == 20 && j >= -5 && j < 15;
            double t = (on_panel ? 5.0 : 10.0) / dx;
            if (dz < 0 && -1.5 / dz < t) t = -1.5 / dz;  // the ground first
            if (mixed) t = (5.0 + 5.0 * u(rng)) / dx;
            append(xyz, station[0] + t * dx, station[1] + t * dy, station[2] + t * dz);
            if (is_veil) is_veil->push_back(mixed ? 1.0 : 0.0);
        }
    }
    return xyz;
}

}  // namespace pco_test
