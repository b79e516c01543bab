#include "rheovane/analysis/omega.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "blocking.hpp"
#include "unwrapper.hpp"

namespace rheovane::analysis {

std::vector<double> unwrap(std::span<const double> theta, double period) {
  std::vector<double> out(theta.begin(), theta.end());
  if (!(period > 0.0) || out.empty()) return out;
  bool have_prev = false;
  double prev_raw = 0.0, acc = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double raw = theta[i];
    if (!std::isfinite(raw)) continue;
    if (!have_prev) {
      acc = raw;
      have_prev = true;
    } else {
      double d = raw - prev_raw;
      d -= period * std::floor(d / period + 0.5);
      acc += d;
    }
    prev_raw = raw;
    out[i] = acc;
  }
  return out;
}

namespace {

// A flag array shorter than the data marks the samples beyond it as invalid.
bool sample_ok(const Series& s, std::size_t i) {
  return s.valid.empty() || (i < s.valid.size() && s.valid[i] != 0);
}

struct Clean {
  std::vector<double> t, y;
};

// Valid, finite samples in time order, unwrapped.
Clean clean_series(const Series& s, const OmegaOptions& o) {
  const std::size_t n = std::min(s.t.size(), s.v.size());
  std::vector<std::size_t> idx;
  idx.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!sample_ok(s, i)) continue;
    if (std::isfinite(s.t[i]) && std::isfinite(s.v[i])) idx.push_back(i);
  }
  if (!std::is_sorted(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return s.t[a] < s.t[b]; })) {
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return s.t[a] < s.t[b]; });
  }
  Clean c;
  c.t.reserve(idx.size());
  c.y.reserve(idx.size());
  for (auto i : idx) {
    c.t.push_back(s.t[i]);
    c.y.push_back(s.v[i]);
  }
  if (o.wrap_period_rad > 0.0) {
    detail::Unwrapper u(o.wrap_period_rad);
    for (std::size_t i = 0; i < c.y.size(); ++i) c.y[i] = u.next(c.t[i], c.y[i]);
  }
  return c;
}

}  // namespace

OmegaEstimate estimate_omega(const Series& theta, const OmegaOptions& options) {
  // Fast path: nothing to drop, sort or unwrap, so no copy.
  const std::size_t n = std::min(theta.t.size(), theta.v.size());
  bool clean = options.wrap_period_rad <= 0.0 && (theta.valid.empty() || theta.valid.size() >= n);
  for (std::size_t i = 0; clean && i < n; ++i)
    clean = sample_ok(theta, i) && std::isfinite(theta.t[i]) && std::isfinite(theta.v[i]) && (i == 0 || theta.t[i] >= theta.t[i - 1]);
  if (clean)
    return detail::estimate_from_clean(std::span<const double>(theta.t.data(), n), std::span<const double>(theta.v.data(), n),
                                       options);
  const Clean c = clean_series(theta, options);
  return detail::estimate_from_clean(c.t, c.y, options);
}

OmegaEstimate detail::estimate_from_clean(std::span<const double> t, std::span<const double> y,
                                          const OmegaOptions& options) {
  OmegaEstimate e;
  struct {
    std::span<const double> t, y;
  } c{t, y};
  const std::size_t n = c.t.size();
  e.samples_used = n;
  if (n == 0) return e;
  e.t_span_s = c.t.back() - c.t.front();
  if (n < 3 || !(e.t_span_s > 0.0)) return e;

  // Two passes, shifted to the first sample, for accuracy on long records.
  const double t0 = c.t.front(), y0 = c.y.front();
  double st = 0.0, sy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    st += c.t[i] - t0;
    sy += c.y[i] - y0;
  }
  const double nn = static_cast<double>(n);
  const double tm = st / nn, ym = sy / nn;
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = (c.t[i] - t0) - tm;
    const double dy = (c.y[i] - y0) - ym;
    sxx += dt * dt;
    sxy += dt * dy;
  }
  const double b = sxy / sxx;
  e.omega_rad_s = b;
  e.ok = true;

  // Residuals and influence terms u_i = (t_i - tbar) r_i.
  std::vector<double> u(n);
  double rss = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = (c.t[i] - t0) - tm;
    const double r = ((c.y[i] - y0) - ym) - b * dt;
    rss += r * r;
    u[i] = dt * r;
  }
  e.naive_stderr_rad_s = std::sqrt(rss / (nn - 2.0) / sxx);

  // Block sums level by level, pairing neighbours (the trailing partial block kept): O(n).
  std::vector<detail::BlockLevel> levels;
  std::vector<double>& sums = u;
  std::size_t len = n;
  for (std::size_t bs = 1;; bs *= 2) {
    detail::BlockLevel l;
    l.block_size = bs;
    l.blocks = len;
    double ss = 0.0;
    for (std::size_t k = 0; k < len; ++k) ss += sums[k] * sums[k];
    l.sum_sq = ss;
    levels.push_back(l);
    if (len <= 1) break;
    const std::size_t half = (len + 1) / 2;
    for (std::size_t k = 0; k < half; ++k) sums[k] = 2 * k + 1 < len ? sums[2 * k] + sums[2 * k + 1] : sums[2 * k];
    len = half;
  }
  const auto choice = detail::choose_block_level(levels, n, options.min_blocks);
  e.stderr_rad_s = std::sqrt(choice.variance_sum) / sxx;
  e.block_size = choice.block_size;
  e.stderr_converged = choice.converged;
  if (!e.stderr_converged) {
    // The residuals stay correlated over the whole record, as when the noise is in the velocity
    // itself (theta integrates it): their blocking underestimates. The spread of per-block
    // slopes (batch means) stays right in that case, so the larger of the two is reported.
    detail::SlopeLadder ladder;
    for (std::size_t i = 0; i < n; ++i) ladder.push(c.t[i] - t0, c.y[i] - y0);
    std::size_t m = 0;
    const double se_bm = ladder.stderr_of_mean(options.min_blocks, &m);
    if (se_bm > e.stderr_rad_s) {
      e.stderr_rad_s = se_bm;
      e.block_size = m;
    }
  }
  e.stalled = std::fabs(e.omega_rad_s) <= std::max(options.stall_threshold_rad_s, 2.0 * e.stderr_rad_s);
  return e;
}

Series instantaneous_omega(const Series& theta, double window_s, const OmegaOptions& options) {
  if (!(window_s > 0.0)) throw std::invalid_argument("instantaneous_omega: window_s must be > 0");
  const std::size_t n = std::min(theta.t.size(), theta.v.size());
  Series out;
  out.t.assign(theta.t.begin(), theta.t.begin() + static_cast<std::ptrdiff_t>(n));
  out.v.assign(n, std::numeric_limits<double>::quiet_NaN());
  out.valid.assign(n, 0);

  // Valid samples in time order (indices into theta), unwrapped.
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < n; ++i)
    if (sample_ok(theta, i) && std::isfinite(theta.t[i]) && std::isfinite(theta.v[i])) idx.push_back(i);
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return theta.t[a] < theta.t[b]; });
  const std::size_t m = idx.size();
  if (m < 3) return out;
  std::vector<double> t(m), y(m);
  for (std::size_t j = 0; j < m; ++j) {
    t[j] = theta.t[idx[j]];
    y[j] = theta.v[idx[j]];
  }
  if (options.wrap_period_rad > 0.0) {
    detail::Unwrapper u(options.wrap_period_rad);
    for (std::size_t j = 0; j < m; ++j) y[j] = u.next(t[j], y[j]);
  }

  // Sliding window [lo, hi) of samples with |t_j - t_c| <= window_s / 2. Running sums are kept
  // relative to a reference sample and rebuilt whenever the centre has moved a window length
  // past it, which bounds the cancellation to window scale (amortised O(1) per sample).
  const double half = 0.5 * window_s;
  std::size_t lo = 0, hi = 0, ref = 0;
  double s0 = 0, s1 = 0, s2 = 0, sy = 0, sty = 0;
  auto add = [&](std::size_t j, double sign) {
    const double dt = t[j] - t[ref], dy = y[j] - y[ref];
    s0 += sign;
    s1 += sign * dt;
    s2 += sign * dt * dt;
    sy += sign * dy;
    sty += sign * dt * dy;
  };
  auto rebuild = [&](std::size_t new_ref) {
    ref = new_ref;
    s0 = s1 = s2 = sy = sty = 0;
    for (std::size_t j = lo; j < hi; ++j) add(j, 1.0);
  };
  std::size_t since_rebuild = 0;
  for (std::size_t c = 0; c < m; ++c) {
    while (hi < m && t[hi] - t[c] <= half) add(hi++, 1.0);
    while (lo < hi && t[c] - t[lo] > half) add(lo++, -1.0);
    if (++since_rebuild > 2 * (hi - lo) + 16) {
      rebuild(c);
      since_rebuild = 0;
    }
    if (s0 < 3.0) continue;
    const double mt = s1 / s0, my = sy / s0;
    const double vxx = s2 - s0 * mt * mt;
    const double vxy = sty - s0 * mt * my;
    if (!(vxx > 0.0)) continue;
    out.v[idx[c]] = vxy / vxx;
    out.valid[idx[c]] = 1;
  }
  return out;
}

}  // namespace rheovane::analysis
