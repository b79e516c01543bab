#pragma once
// The end of a run's start-up transient, by MSER-5 (White 1997; Franklin & White 2008): batch the
// series into means of `batch` values, and cut the d batches that minimise the squared standard
// error of the rest, sum((Y_j - mean)^2) / (m - d)^2, over d up to half the batches. A minimum on
// that edge means the series is still drifting: no cut is trusted, and the run must go on.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace rheovane::campaign {

// The number of leading values to discard (a multiple of batch), or nullopt while the series is
// still drifting or too short (fewer than 4 batches).
std::optional<std::size_t> mser_cut(std::span<const double> y, std::size_t batch = 5);

// Mean rates over consecutive blocks of `block` time from t0 on: (x(t_k+1) - x(t_k)) / (t_k+1 - t_k),
// t_k the first sample at or after t0 + k block. Exact means of the rate (the probe's velocity, the
// vane's omega), not samples of it.
std::vector<double> block_rates(std::span<const double> t, std::span<const double> x, double t0, double block);

}  // namespace rheovane::campaign
