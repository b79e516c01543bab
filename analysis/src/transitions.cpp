#include "rheovane/analysis/transitions.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

namespace rheovane::analysis {

namespace {

struct Group {
  double f = 0.0;
  std::vector<double> w;    // repeats
  std::vector<double> err;  // their stated errors
};

struct Curve {
  std::vector<double> f, w, err;
};

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

Curve merge(const std::vector<Group>& groups) {
  Curve c;
  for (const auto& g : groups) {
    const double m = mean(g.w);
    double e2 = 0.0;
    for (double e : g.err) e2 += e * e;
    double err = std::sqrt(e2) / static_cast<double>(g.w.size());
    if (g.w.size() >= 2) {
      double ss = 0.0;
      for (double x : g.w) ss += (x - m) * (x - m);
      const double sem = std::sqrt(ss / static_cast<double>(g.w.size() - 1) / static_cast<double>(g.w.size()));
      err = std::max(err, sem);
    }
    c.f.push_back(g.f);
    c.w.push_back(m);
    c.err.push_back(err);
  }
  return c;
}

double interp(double fa, double wa, double fb, double wb, double level) {
  if (wb == wa) return 0.5 * (fa + fb);
  return fa + (level - wa) / (wb - wa) * (fb - fa);
}

struct Core {
  bool moving = false;
  std::size_t imax = 0;
  double wmax = 0.0, wmax_err = 0.0;
  std::optional<double> fit_level;  // set: wmax from the quadratic over the top at this level
  std::optional<double> f1, f1_half, f2, f2_half;
  std::string note;
};

// Noise of a curve without stated errors: the median absolute step between neighbours, as a
// Gaussian sigma (steps have sqrt(2) sigma; median |N(0,1)| = 0.6745). A smooth rise adds
// little to the median, so this measures the scatter, not the signal, for 5 points or more.
double scatter_sigma(const Curve& c) {
  if (c.w.size() < 5) return 0.0;
  std::vector<double> d;
  for (std::size_t i = 1; i < c.w.size(); ++i) d.push_back(std::fabs(c.w[i] - c.w[i - 1]));
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2] / (0.6745 * std::sqrt(2.0));
}

// The largest value over [first, last] of a weighted quadratic fitted to those points, if the
// quadratic describes them within their errors (chi-square within 3 sigma of its distribution).
std::optional<double> quadratic_maximum(const Curve& c, std::size_t first, std::size_t last, bool check_fit) {
  // Weighted least squares of w = a + b x + q x^2, x scaled to [-1, 1] over the points.
  const double mid = 0.5 * (c.f[first] + c.f[last]), half = 0.5 * (c.f[last] - c.f[first]);
  double m[3][4] = {};
  for (std::size_t k = first; k <= last; ++k) {
    const double x = (c.f[k] - mid) / half, wt = 1.0 / (c.err[k] * c.err[k]);
    const double basis[3] = {1.0, x, x * x};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += wt * basis[i] * basis[j];
      m[i][3] += wt * basis[i] * c.w[k];
    }
  }
  for (int i = 0; i < 3; ++i) {  // Gauss-Jordan; the normal matrix is positive definite
    if (!(std::fabs(m[i][i]) > 0.0)) return std::nullopt;
    for (int r = 0; r < 3; ++r) {
      if (r == i) continue;
      const double g = m[r][i] / m[i][i];
      for (int j = i; j < 4; ++j) m[r][j] -= g * m[i][j];
    }
  }
  const double a = m[0][3] / m[0][0], b = m[1][3] / m[1][1], q = m[2][3] / m[2][2];
  auto fit = [&](double x) { return a + b * x + q * x * x; };
  double chi2 = 0.0;
  for (std::size_t k = first; k <= last; ++k) {
    const double r = (c.w[k] - fit((c.f[k] - mid) / half)) / c.err[k];
    chi2 += r * r;
  }
  const double dof = static_cast<double>(last - first + 1) - 3.0;
  if (check_fit && !(chi2 <= dof + 3.0 * std::sqrt(2.0 * dof))) return std::nullopt;
  double best = std::max(fit(-1.0), fit(1.0));
  if (q < 0.0) {
    const double xv = -b / (2.0 * q);
    if (xv > -1.0 && xv < 1.0) best = std::max(best, fit(xv));
  }
  if (!std::isfinite(best)) return std::nullopt;
  return best;
}

// The maximum of the curve without the largest point's selection bias. On a plateau measured at
// many frequencies the largest of the noisy points is the luckiest one (2.3 sigma high among 60),
// which raises the f2 threshold and puts f2 low, more so the finer the sweep. The top of the
// curve, the contiguous points around the largest one above 80 % of it (then 90 %, 95 %), is
// chosen by the curve's shape rather than by the noise (a 2-sigma band around the largest point
// would keep the other lucky points and little else); a weighted quadratic over the top (4
// points or more) gives the maximum as the fit's largest value there: its vertex on a peak,
// about the mean on a plateau. It stays the largest point where no quadratic describes the top
// within the errors (a cusp, or noise-free points), with fewer than 4 points on the top (nothing
// to check the fit against), without errors, or with the largest point at an end of the sweep
// (the curve may still be rising there).
struct FittedMaximum {
  double value = 0.0;
  double fraction = 0.0;  // the top's level it was fitted at
};

// `level`: the level the measured curve's maximum was fitted at, for the bootstrap's resamples:
// each carries the noise twice over, so it would fail the fit's check and fall back to its
// luckiest point; it is fitted at the same level, unchecked, for the spread of the same estimate.
std::optional<FittedMaximum> fitted_maximum(const Curve& c, std::size_t imax, std::optional<double> level) {
  const std::size_t n = c.f.size();
  const double wmax = c.w[imax];  // the largest point
  if (!(c.err[imax] > 0.0) || imax == 0 || imax + 1 == n) return std::nullopt;
  // The top narrows until a quadratic describes it: an asymmetric peak (a steep rise, a slow
  // fall) is a parabola only near its maximum.
  const std::vector<double> levels = level ? std::vector<double>{*level} : std::vector<double>{0.8, 0.9, 0.95};
  for (const double fraction : levels) {
    auto on_top = [&](std::size_t k) { return c.err[k] > 0.0 && c.w[k] >= fraction * wmax; };
    std::size_t first = imax, last = imax;
    while (first > 0 && on_top(first - 1)) --first;
    while (last + 1 < n && on_top(last + 1)) ++last;
    if (last - first < 3) return std::nullopt;
    if (const auto m = quadratic_maximum(c, first, last, !level)) return FittedMaximum{*m, fraction};
  }
  return std::nullopt;
}

Core detect_core(const Curve& c, const TransitionOptions& o, bool check_significance,
                 std::optional<double> fit_level = std::nullopt) {
  Core r;
  const std::size_t n = c.f.size();
  if (n == 0) {
    r.note = "no points";
    return r;
  }
  r.imax = static_cast<std::size_t>(std::max_element(c.w.begin(), c.w.end()) - c.w.begin());
  r.wmax = c.w[r.imax];
  r.wmax_err = c.err[r.imax];
  if (check_significance) {
    std::ostringstream os;
    if (!(r.wmax > 0.0)) {
      os << "omega_max = " << r.wmax << " is not positive: no motion in the sweep";
      r.note = os.str();
      return r;
    }
    // Motion is significant where any point is: on an intermittent curve (bursts of motion, as
    // the DEM rig's bed gives at 2 s per point) the largest point can be the noisiest one while a
    // smaller burst stands 4 errors clear of zero.
    bool any_significant = !(r.wmax_err > 0.0);
    for (std::size_t i = 0; i < n; ++i)
      any_significant = any_significant || (c.err[i] > 0.0 && c.w[i] > o.min_significance * c.err[i]);
    if (!any_significant) {
      os << "omega_max = " << r.wmax << " +- " << r.wmax_err << " is below " << o.min_significance
         << " errors, and no point stands that many errors above zero: no significant motion, no transition reported";
      r.note = os.str();
      return r;
    }
    bool any_error = false;
    for (double e : c.err) any_error = any_error || e > 0.0;
    if (!any_error) {
      const double sigma = scatter_sigma(c);
      if (sigma > 0.0 && !(r.wmax > o.min_significance * sigma)) {
        os << "omega_max = " << r.wmax << " is below " << o.min_significance << " x the curve's own scatter ("
           << sigma << "; no errors given): no significant motion, no transition reported";
        r.note = os.str();
        return r;
      }
    }
  }
  r.moving = true;
  // The measured curve chooses whether (and at which level) omega_max is fitted; a resample
  // follows its choice.
  if (check_significance || fit_level) {
    if (const auto fitted = fitted_maximum(c, r.imax, fit_level)) {
      r.wmax = fitted->value;
      r.fit_level = fitted->fraction;
    }
  }
  const double thr1 = o.onset_fraction * r.wmax;
  // Last point before the maximum that is below the onset threshold.
  std::optional<std::size_t> below;
  for (std::size_t i = 0; i < r.imax; ++i)
    if (c.w[i] < thr1) below = i;
  if (below) {
    const std::size_t j = *below;
    r.f1 = interp(c.f[j], c.w[j], c.f[j + 1], c.w[j + 1], thr1);
    r.f1_half = 0.5 * (c.f[j + 1] - c.f[j]);
  } else {
    r.note = "omega is above the onset threshold from the lowest frequency on: f1 is below the sweep";
  }
  const double thr2 = o.recovery_fraction * r.wmax;
  for (std::size_t i = r.imax + 1; i < n; ++i) {
    if (c.w[i] < thr2) {
      r.f2 = interp(c.f[i - 1], c.w[i - 1], c.f[i], c.w[i], thr2);
      r.f2_half = 0.5 * (c.f[i] - c.f[i - 1]);
      break;
    }
  }
  if (!r.f2) {
    std::ostringstream os;
    if (!r.note.empty()) os << r.note << "; ";
    os << "omega never falls below " << o.recovery_fraction << " omega_max after f_max: no f2 in the sweep";
    r.note = os.str();
  }
  return r;
}

double stddev(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean(v);
  double ss = 0.0;
  for (double x : v) ss += (x - m) * (x - m);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

}  // namespace

Transitions detect_transitions(std::span<const SweepPoint> points, const TransitionOptions& options) {
  std::vector<SweepPoint> pts;
  for (const auto& p : points)
    if (std::isfinite(p.frequency_hz) && std::isfinite(p.omega)) pts.push_back(p);
  std::stable_sort(pts.begin(), pts.end(),
                   [](const SweepPoint& a, const SweepPoint& b) { return a.frequency_hz < b.frequency_hz; });
  std::vector<Group> groups;
  for (const auto& p : pts) {
    const double tol = 1e-9 * std::max(1.0, std::fabs(p.frequency_hz));
    if (groups.empty() || std::fabs(p.frequency_hz - groups.back().f) > tol) groups.push_back(Group{p.frequency_hz, {}, {}});
    groups.back().w.push_back(p.omega);
    groups.back().err.push_back(std::isfinite(p.omega_err) ? std::fabs(p.omega_err) : 0.0);
  }
  const Curve curve = merge(groups);
  const Core core = detect_core(curve, options, true);

  Transitions t;
  t.frequencies = curve.f.size();
  t.omega_max = core.wmax;
  t.omega_max_err = core.wmax_err;
  t.note = core.note;
  t.moving = core.moving;
  if (!core.moving) return t;
  t.onset_omega = options.onset_fraction * core.wmax;
  t.recovery_omega = options.recovery_fraction * core.wmax;
  t.f_max_hz = curve.f[core.imax];
  {
    const std::size_t i = core.imax, n = curve.f.size();
    double lo = i > 0 ? curve.f[i] - curve.f[i - 1] : 0.0;
    double hi = i + 1 < n ? curve.f[i + 1] - curve.f[i] : 0.0;
    t.f_max_err_hz = 0.5 * std::max(lo, hi);
  }

  // Bootstrap: over repeats where there are any, otherwise over the stated errors.
  bool repeats = false, errors = false;
  for (const auto& g : groups) repeats = repeats || g.w.size() >= 2;
  for (double e : curve.err) errors = errors || e > 0.0;
  std::vector<double> f1s, f2s, wmaxs;
  if (repeats || errors) {
    constexpr std::size_t kResamples = 400;
    std::mt19937_64 rng(0x5eedf1f2ULL);
    std::normal_distribution<double> gauss(0.0, 1.0);
    t.bootstrap_resamples = kResamples;
    Curve b = curve;
    for (std::size_t r = 0; r < kResamples; ++r) {
      for (std::size_t gi = 0; gi < groups.size(); ++gi) {
        const auto& g = groups[gi];
        // Every merged point varies by its error (the larger of its repeats' standard error and
        // their stated errors). Resampling 2 or 3 repeats would shrink the spread by (n-1)/n, and
        // holding the points measured once fixed would drop their noise from a curve with a few
        // repeated points, as an adaptive sweep's is. Repeats without any error are resampled.
        if (curve.err[gi] > 0.0) {
          b.w[gi] = curve.w[gi] + curve.err[gi] * gauss(rng);
        } else if (g.w.size() >= 2) {
          std::uniform_int_distribution<std::size_t> pick(0, g.w.size() - 1);
          double s = 0.0;
          for (std::size_t k = 0; k < g.w.size(); ++k) s += g.w[pick(rng)];
          b.w[gi] = s / static_cast<double>(g.w.size());
        }
      }
      const Core bc = detect_core(b, options, false, core.fit_level);
      if (bc.f1) f1s.push_back(*bc.f1);
      if (bc.f2) f2s.push_back(*bc.f2);
      if (bc.moving) wmaxs.push_back(bc.wmax);
    }
  }
  // A fitted maximum's error is its spread over the resamples (the largest point's own error
  // belongs to that point, not to the fit over several).
  if (core.fit_level && wmaxs.size() >= 2) t.omega_max_err = stddev(wmaxs);
  if (core.f1) {
    t.f1_hz = core.f1;
    t.f1_err_hz = std::hypot(*core.f1_half, stddev(f1s));
  }
  if (core.f2) {
    t.f2_hz = core.f2;
    t.f2_err_hz = std::hypot(*core.f2_half, stddev(f2s));
  }
  return t;
}

double theory_f1_hz(double amplitude_m, double g) {
  if (!(amplitude_m > 0.0) || !(g > 0.0)) throw std::invalid_argument("theory_f1_hz: amplitude and g must be > 0");
  return std::sqrt(g / amplitude_m) / (2.0 * std::numbers::pi);
}

double capozza_f2_hz(double amplitude_m, double g) {
  return std::sqrt(2.0 * std::numbers::pi) * theory_f1_hz(amplitude_m, g);
}

std::string to_string(Regime r) {
  switch (r) {
    case Regime::frictional: return "frictional";
    case Regime::fluidized: return "fluidized";
    case Regime::recovered: return "recovered";
  }
  return "?";
}

Regime classify_point(double frequency_hz, double omega, const Transitions& t) {
  if (!t.moving || !t.f1_hz) return Regime::frictional;
  if (frequency_hz < *t.f1_hz) return Regime::frictional;
  if (t.f2_hz && frequency_hz >= *t.f2_hz) return Regime::recovered;
  const double stall = t.onset_omega > 0.0 ? t.onset_omega : 0.0;
  if (!(std::fabs(omega) > stall)) return Regime::frictional;  // stalled
  return Regime::fluidized;
}

}  // namespace rheovane::analysis
