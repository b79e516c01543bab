#pragma once
// Angular velocity of the vane from its angle record theta(t).
#include <cstddef>
#include <span>
#include <vector>

#include "rheovane/analysis/series.hpp"

namespace rheovane::analysis {

struct OmegaOptions {
  double wrap_period_rad = 0.0;      // > 0: theta is wrapped modulo this (e.g. 2 pi); unwrap first
  double stall_threshold_rad_s = 0;  // |omega| below max(this, 2 stderr) counts as stalled
  // Blocking: levels with fewer blocks than this are not used to pick the standard error.
  std::size_t min_blocks = 8;
};

struct OmegaEstimate {
  double omega_rad_s = 0.0;   // least-squares slope of unwrapped theta(t)
  double stderr_rad_s = 0.0;  // standard error, corrected for correlated residuals (blocking)
  std::size_t samples_used = 0;
  bool stalled = false;
  bool ok = false;  // false when fewer than 3 valid samples or zero time span
  // Added detail (not needed by most callers):
  double naive_stderr_rad_s = 0.0;  // textbook OLS standard error (assumes white residuals)
  std::size_t block_size = 1;       // blocking level chosen (samples per block)
  bool stderr_converged = false;    // false: record too short for the correlation time seen
  double t_span_s = 0.0;            // last - first valid time
};

// Valid samples (flag set, t and v finite), sorted by time, unwrapped when wrap_period_rad > 0,
// then an ordinary least-squares line. The standard error comes from blocking the slope's
// influence terms u_i = (t_i - tbar) r_i (block sizes 1, 2, 4, ...; a block-sum, HAC-style
// variance per level with an m/(m-2) small-sample factor) and picks the smallest block size B
// with B^3 > 2 n (V_B / V_1)^2 (Lee, Needs & Towler 2011), so correlated noise widens the bar.
// When no level converges (noise in the velocity itself: theta integrates it, and the residuals
// stay correlated over the whole record), the larger of that and the batch-means error of the
// per-block slopes is reported, and stderr_converged stays false.
OmegaEstimate estimate_omega(const Series& theta, const OmegaOptions& options = {});

// Unwraps an angle record wrapped modulo period (successive steps folded into [-period/2,
// period/2)). Non-finite values are copied through and do not break the unwrapping.
std::vector<double> unwrap(std::span<const double> theta, double period);

// Instantaneous omega(t): least-squares slope over a centred window of window_s seconds around
// each valid sample (non-uniform times and flagged samples handled). The result has the same
// length as theta; valid = 0 where the sample is flagged or its window holds < 3 samples.
// O(n) overall.
Series instantaneous_omega(const Series& theta, double window_s, const OmegaOptions& options = {});

}  // namespace rheovane::analysis
