#include "rheovane/analysis/fits.hpp"

#include <cmath>
#include <vector>

namespace rheovane::analysis {

namespace {

struct Pts {
  std::vector<double> x, y, w;
  bool weighted = false;
};

Pts collect(std::span<const double> x, std::span<const double> y, std::span<const double> yerr) {
  Pts p;
  const std::size_t n = std::min(x.size(), y.size());
  bool weighted = yerr.size() >= n && n > 0;
  for (std::size_t i = 0; i < n && weighted; ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i]) && !(yerr[i] > 0.0 && std::isfinite(yerr[i]))) weighted = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
    p.x.push_back(x[i]);
    p.y.push_back(y[i]);
    p.w.push_back(weighted ? 1.0 / (yerr[i] * yerr[i]) : 1.0);
  }
  p.weighted = weighted;
  return p;
}

}  // namespace

LineFit fit_line(std::span<const double> x, std::span<const double> y, std::span<const double> yerr) {
  const Pts p = collect(x, y, yerr);
  LineFit f;
  f.weighted = p.weighted;
  const std::size_t n = p.x.size();
  if (n < (p.weighted ? 2u : 3u)) return f;
  double sw = 0, sx = 0, sy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sw += p.w[i];
    sx += p.w[i] * p.x[i];
    sy += p.w[i] * p.y[i];
  }
  const double xm = sx / sw, ym = sy / sw;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += p.w[i] * (p.x[i] - xm) * (p.x[i] - xm);
    sxy += p.w[i] * (p.x[i] - xm) * (p.y[i] - ym);
  }
  if (!(sxx > 0.0)) return f;
  f.slope = sxy / sxx;
  f.intercept = ym - f.slope * xm;
  double chi2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = p.y[i] - f.intercept - f.slope * p.x[i];
    chi2 += p.w[i] * r * r;
  }
  f.chi2 = chi2;
  f.dof = n - 2;
  const double s2 = p.weighted ? 1.0 : chi2 / static_cast<double>(n - 2);
  f.slope_err = std::sqrt(s2 / sxx);
  f.intercept_err = std::sqrt(s2 * (1.0 / sw + xm * xm / sxx));
  f.ok = true;
  return f;
}

LineFit fit_proportional(std::span<const double> x, std::span<const double> y, std::span<const double> yerr) {
  const Pts p = collect(x, y, yerr);
  LineFit f;
  f.weighted = p.weighted;
  const std::size_t n = p.x.size();
  if (n < (p.weighted ? 1u : 2u)) return f;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += p.w[i] * p.x[i] * p.x[i];
    sxy += p.w[i] * p.x[i] * p.y[i];
  }
  if (!(sxx > 0.0)) return f;
  f.slope = sxy / sxx;
  double chi2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = p.y[i] - f.slope * p.x[i];
    chi2 += p.w[i] * r * r;
  }
  f.chi2 = chi2;
  f.dof = n - 1;
  const double s2 = p.weighted ? 1.0 : chi2 / static_cast<double>(n - 1);
  f.slope_err = std::sqrt(s2 / sxx);
  f.ok = true;
  return f;
}

LineFit fit_ratio_vs_restitution(std::span<const double> restitution, std::span<const double> f2_over_f1,
                                 std::span<const double> err) {
  std::vector<double> x;
  x.reserve(restitution.size());
  for (double e : restitution) x.push_back(std::fabs(e) < 1.0 ? 1.0 / (1.0 - e * e) : NAN);
  return fit_line(x, f2_over_f1, err);
}

LineFit fit_omega_max_vs_amplitude(std::span<const double> amplitude_m, std::span<const double> omega_max,
                                   std::span<const double> err) {
  return fit_proportional(amplitude_m, omega_max, err);
}

}  // namespace rheovane::analysis
