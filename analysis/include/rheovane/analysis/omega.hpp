#pragma once
// Angular velocity of the vane from its angle record theta(t).
#include <cstddef>

#include "rheovane/analysis/series.hpp"

namespace rheovane::analysis {

struct OmegaOptions {
  double wrap_period_rad = 0.0;      // > 0: theta is wrapped modulo this (e.g. 2 pi); unwrap first
  double stall_threshold_rad_s = 0;  // |omega| below max(this, 2 stderr) counts as stalled
};

struct OmegaEstimate {
  double omega_rad_s = 0.0;   // least-squares slope of unwrapped theta(t)
  double stderr_rad_s = 0.0;  // standard error, corrected for correlated residuals (blocking)
  std::size_t samples_used = 0;
  bool stalled = false;
  bool ok = false;  // false when fewer than 3 valid samples or zero time span
};

OmegaEstimate estimate_omega(const Series& theta, const OmegaOptions& options = {});

}  // namespace rheovane::analysis
