// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Argument checks and the progress/cancel plumbing shared by both stages (private).
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <vector>

#include <omp.h>

#include "pco/types.h"

namespace pco {
namespace detail {

inline void requireK(const char* function, int k, int min_k, std::size_t n, const char* name = "k_neighbors") {
    if (k < min_k || static_cast<std::size_t>(k) > n - 1) {
        throw std::invalid_argument(std::string(function) + ": " + name + " must be in [" +
                                    std::to_string(min_k) + ", " + std::to_string(n - 1) +
                                    "] for " + std::to_string(n) + " points, got " +
                                    std::to_string(k));
    }
}

/// The median absolute deviation times this is σ for normally distributed values.
constexpr double kMadToSigma = 1.4826;

/// The median of \p values (the mean of the two middle ones for an even count), reordering them; empty: 0.
inline double medianOf(std::vector<double>& values) {
    if (values.empty()) return 0.0;
    const std::size_t mid = values.size() / 2;
    std::nth_element(values.begin(), values.begin() + mid, values.end());
    if (values.size() % 2) return values[mid];
    return 0.5 * (values[mid] + *std::max_element(values.begin(), values.begin() + mid));
}

inline int threadCount(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

/// Calls \p progress, if any, with \p percent; throws Cancelled if it asks to stop.
inline void report(const ProgressFn& progress, int percent) {
    if (progress && !progress(percent)) throw Cancelled();
}

/// Building the kd-tree takes about a tenth of a whole run: the progress up to its end.
constexpr int kIndexPercent = 10;

/// Counts finished items from any thread; only the thread that constructed it (the caller's,
/// which is OpenMP's thread 0 in the parallel regions below) calls the user's ProgressFn.
class Progress {
public:
    Progress(const ProgressFn& fn, std::size_t total, int first_percent, int last_percent)
        : fn_(fn), total_(total ? total : 1), first_(first_percent), span_(last_percent - first_percent) {}

    /// Call after each item; returns false once the work should stop.
    bool advance() {
        const std::size_t done = ++done_;
        if (fn_ && omp_get_thread_num() == 0) {
            const int percent = first_ + static_cast<int>(span_ * done / total_);
            if (percent != last_reported_) {
                last_reported_ = percent;
                if (!fn_(percent)) cancelled_ = true;
            }
        }
        return !cancelled_.load(std::memory_order_relaxed);
    }

    void throwIfCancelled() const {
        if (cancelled_) throw Cancelled();
    }

private:
    ProgressFn fn_;  // a copy: callers may pass a temporary
    std::size_t total_;
    int first_, span_;
    int last_reported_ = -1;
    std::atomic<std::size_t> done_{0};
    std::atomic<bool> cancelled_{false};
};

}  // namespace detail
}  // namespace pco
