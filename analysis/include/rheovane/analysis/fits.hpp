#pragma once
// Straight-line fits across sweeps: f2/f1 against (1 - e^2)^-1 across materials or scenes, and
// omega_max = b A across drive amplitudes.
#include <cstddef>
#include <span>

namespace rheovane::analysis {

struct LineFit {
  double slope = 0.0, slope_err = 0.0;
  double intercept = 0.0, intercept_err = 0.0;  // 0 for a fit through the origin
  double chi2 = 0.0;      // weighted: sum ((y - fit) / err)^2; unweighted: residual sum of squares
  std::size_t dof = 0;
  bool weighted = false;  // true when every y error is > 0
  bool ok = false;
};

// y = intercept + slope x. Weighted by 1/err^2 when yerr has one error > 0 per point (errors
// from the covariance, not rescaled); otherwise ordinary least squares with errors from the
// residual variance. Non-finite points are skipped. ok = false with fewer than 2 (3 unweighted)
// points or no spread in x.
LineFit fit_line(std::span<const double> x, std::span<const double> y, std::span<const double> yerr = {});
// y = slope x through the origin (same weighting rules; 1 point weighted, 2 unweighted).
LineFit fit_proportional(std::span<const double> x, std::span<const double> y, std::span<const double> yerr = {});

// f2/f1 against x = 1 / (1 - e^2), e the restitution coefficient of each material or scene.
LineFit fit_ratio_vs_restitution(std::span<const double> restitution, std::span<const double> f2_over_f1,
                                 std::span<const double> err = {});
// omega_max = b A.
LineFit fit_omega_max_vs_amplitude(std::span<const double> amplitude_m, std::span<const double> omega_max,
                                   std::span<const double> err = {});

}  // namespace rheovane::analysis
