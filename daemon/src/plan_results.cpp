// The results of the repeats and amplitudes plans, from their runs' points: transitions are found
// again from each run's omega(f) with analysis::detect_transitions (so every run is judged the
// same way and omega_max has its error), then averaged (repeats) or fitted (amplitudes).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "rheovane/analysis/fits.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/daemon/plan_kinds.hpp"

namespace rheovane::daemon {
namespace {

struct RunCurve {
  std::string id;
  double amplitude_mm = 0.0;
  std::map<double, double> omega;      // frequency -> mean omega over the run's own passes
  std::map<double, double> omega_err;  // its stated error (combined over the passes)
  analysis::Transitions transitions;
  double peak = 0.0, peak_err = 0.0;  // omega_max for the b A fit (peak_of)
};

// omega_max as the largest running mean of three neighbouring frequencies. The largest single
// point is biased upwards by the noise (the maximum of a dozen points on a plateau is about
// 1.5 point errors high: 4.87 against the surrogate's 4.66 rad/s per mm), three neighbours cost
// little on a plateau and cut that bias. Its error: the larger of the combined stated errors and
// the three values' own scatter (stated errors can be too small on a short dwell).
void peak_of(RunCurve& c) {
  std::vector<std::pair<double, double>> v;  // omega, error in frequency order
  for (const auto& [f, w] : c.omega) v.emplace_back(w, c.omega_err[f]);
  if (v.size() < 3) {
    c.peak = c.transitions.omega_max;
    c.peak_err = c.transitions.omega_max_err;
    return;
  }
  for (std::size_t i = 1; i + 1 < v.size(); ++i) {
    const double m = (v[i - 1].first + v[i].first + v[i + 1].first) / 3.0;
    if (m <= c.peak) continue;
    double stated = 0.0, scatter = 0.0;
    for (std::size_t k = i - 1; k <= i + 1; ++k) {
      stated += v[k].second * v[k].second;
      scatter += (v[k].first - m) * (v[k].first - m);
    }
    c.peak = m;
    c.peak_err = std::max(std::sqrt(stated) / 3.0, std::sqrt(scatter / 2.0) / std::sqrt(3.0));
  }
}

double plan_number(const json& run, const char* key, double fallback) {
  const json plan = run.value("plan", json::object());
  return plan.is_object() && plan.value(key, json()).is_number() ? plan[key].get<double>() : fallback;
}

RunCurve curve_of(const json& run) {
  RunCurve c;
  c.id = run.value("id", "");
  c.amplitude_mm = plan_number(run, "amplitude_mm", run.value("amplitude_mm", 0.0));
  std::vector<analysis::SweepPoint> points;
  std::map<double, std::pair<double, int>> sums;
  std::map<double, double> err2;
  for (const auto& p : run.value("points", json::array())) {
    if (p.value("status", "") != "ok" || !p.value("omega_rad_s", json()).is_number()) continue;
    const double f = p["frequency_hz"].get<double>(), w = p["omega_rad_s"].get<double>();
    const double e = p.value("omega_err_rad_s", json()).is_number() ? p["omega_err_rad_s"].get<double>() : 0.0;
    points.push_back({f, w, e});
    sums[f].first += w;
    sums[f].second += 1;
    err2[f] += e * e;
  }
  if (points.empty()) throw std::runtime_error(fmt::format("run {} has no measured point", c.id));
  for (const auto& [f, s] : sums) {
    c.omega[f] = s.first / s.second;
    c.omega_err[f] = std::sqrt(err2[f]) / s.second;
  }
  analysis::TransitionOptions options;
  options.recovery_fraction = plan_number(run, "recovery_fraction", 0.5);
  c.transitions = analysis::detect_transitions(points, options);
  if (c.transitions.moving) peak_of(c);
  return c;
}

struct Spread {
  double mean = 0.0, std = 0.0;
  std::size_t n = 0;
};

Spread spread_of(const std::vector<double>& v) {
  Spread s;
  s.n = v.size();
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  if (v.size() > 1) {
    double ss = 0.0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(ss / static_cast<double>(v.size() - 1));
  }
  return s;
}

json spread_json(const Spread& s) {
  return {{"mean", s.n ? json(s.mean) : json()}, {"std", s.n > 1 ? json(s.std) : json()}, {"n", s.n}};
}

json optional_value(const std::optional<double>& v) { return v ? json(*v) : json(); }

// chi2/dof above 1 says the stated errors are too small for the scatter: the errors are scaled by
// its square root (the usual scale factor), both are reported.
json fit_json(const analysis::LineFit& f, double scale_x = 1.0) {
  if (!f.ok) return {{"ok", false}};
  const double scale = f.dof > 0 && f.weighted ? std::sqrt(std::max(1.0, f.chi2 / static_cast<double>(f.dof))) : 1.0;
  return {{"ok", true},
          {"slope", f.slope * scale_x},
          {"slope_err", f.slope_err * scale_x},
          {"slope_err_scaled", f.slope_err * scale_x * scale},
          {"intercept", f.intercept},
          {"intercept_err", f.intercept_err},
          {"chi2", f.chi2},
          {"dof", f.dof},
          {"weighted", f.weighted}};
}

// Across the runs at each frequency: omega, and omega/omega_max against f/f1 (runs with both).
json repeats_curve(const std::vector<RunCurve>& curves) {
  std::map<double, std::vector<double>> omega, norm_y, norm_x;
  for (const auto& c : curves) {
    const auto& t = c.transitions;
    for (const auto& [f, w] : c.omega) {
      omega[f].push_back(w);
      if (t.moving && t.f1_hz && *t.f1_hz > 0.0 && t.omega_max > 0.0) {
        norm_x[f].push_back(f / *t.f1_hz);
        norm_y[f].push_back(w / t.omega_max);
      }
    }
  }
  json rows = json::array();
  for (const auto& [f, values] : omega) {
    const Spread w = spread_of(values), x = spread_of(norm_x[f]), y = spread_of(norm_y[f]);
    rows.push_back({{"frequency_hz", f},
                    {"omega_mean_rad_s", w.mean},
                    {"omega_std_rad_s", w.n > 1 ? json(w.std) : json()},
                    {"runs", w.n},
                    {"f_over_f1", x.n ? json(x.mean) : json()},
                    {"f_over_f1_std", x.n > 1 ? json(x.std) : json()},
                    {"omega_over_omega_max", y.n ? json(y.mean) : json()},
                    {"omega_over_omega_max_std", y.n > 1 ? json(y.std) : json()}});
  }
  return rows;
}

// The typical spread of omega between realizations where the material flows (mean omega above
// half the curve's maximum): the median of std/mean there (the seed: about 15 %).
json flowing_spread(const json& rows) {
  double top = 0.0;
  for (const auto& r : rows) top = std::max(top, r["omega_mean_rad_s"].get<double>());
  std::vector<double> rel;
  for (const auto& r : rows) {
    const double m = r["omega_mean_rad_s"].get<double>();
    if (m > 0.5 * top && r["omega_std_rad_s"].is_number()) rel.push_back(r["omega_std_rad_s"].get<double>() / m);
  }
  if (rel.empty()) return json();
  std::sort(rel.begin(), rel.end());
  return rel[rel.size() / 2];
}

}  // namespace

json repeats_result(const std::vector<json>& runs) {
  if (runs.size() < 2) throw std::runtime_error("a repeats result needs two runs at least");
  std::vector<RunCurve> curves;
  for (const auto& r : runs) curves.push_back(curve_of(r));
  std::vector<double> f1, f2, wmax;
  json per_run = json::array();
  for (const auto& c : curves) {
    const auto& t = c.transitions;
    if (t.f1_hz) f1.push_back(*t.f1_hz);
    if (t.f2_hz) f2.push_back(*t.f2_hz);
    if (t.moving) wmax.push_back(t.omega_max);
    per_run.push_back({{"run_id", c.id},
                       {"f1_hz", optional_value(t.f1_hz)},
                       {"f2_hz", optional_value(t.f2_hz)},
                       {"omega_max_rad_s", t.moving ? json(t.omega_max) : json()},
                       {"note", t.note}});
  }
  const json rows = repeats_curve(curves);
  return {{"kind", "repeats"},
          {"realizations", curves.size()},
          {"runs", per_run},
          {"f1_hz", spread_json(spread_of(f1))},
          {"f2_hz", spread_json(spread_of(f2))},
          {"omega_max_rad_s", spread_json(spread_of(wmax))},
          {"relative_spread_flowing", flowing_spread(rows)},
          {"curve", rows}};
}

json amplitudes_result(const std::vector<json>& runs) {
  if (runs.size() < 3) throw std::runtime_error("an amplitudes result needs three runs at least");
  std::vector<double> x, f1, f1_err, log_a, log_f1, log_f1_err, a_mm, wmax, wmax_err;
  json per_run = json::array();
  for (const auto& r : runs) {
    RunCurve c = curve_of(r);
    const auto& t = c.transitions;
    const double theory = analysis::theory_f1_hz(c.amplitude_mm * 1e-3);
    per_run.push_back({{"run_id", c.id},
                       {"amplitude_mm", c.amplitude_mm},
                       {"f1_theory_hz", theory},
                       {"f1_hz", optional_value(t.f1_hz)},
                       {"f1_err_hz", optional_value(t.f1_err_hz)},
                       {"f2_hz", optional_value(t.f2_hz)},
                       {"f2_err_hz", optional_value(t.f2_err_hz)},
                       {"omega_max_rad_s", t.moving ? json(c.peak) : json()},
                       {"omega_max_err_rad_s", t.moving ? json(c.peak_err) : json()},
                       {"omega_max_single_point_rad_s", t.moving ? json(t.omega_max) : json()},
                       {"note", t.note}});
    if (t.f1_hz && t.f1_err_hz && *t.f1_err_hz > 0.0) {
      x.push_back(theory);
      f1.push_back(*t.f1_hz);
      f1_err.push_back(*t.f1_err_hz);
      log_a.push_back(std::log(c.amplitude_mm));
      log_f1.push_back(std::log(*t.f1_hz));
      log_f1_err.push_back(*t.f1_err_hz / *t.f1_hz);
    }
    if (t.moving && c.peak_err > 0.0) {
      a_mm.push_back(c.amplitude_mm);
      wmax.push_back(c.peak);
      wmax_err.push_back(c.peak_err);
    }
  }
  json result = {{"kind", "amplitudes"}, {"runs", per_run}};
  // f1 = k sqrt(g/A)/2pi: k = 1 is the law (Capozza et al.); p in f1 ~ A^p, -1/2 for it.
  result["f1_vs_theory"] = fit_json(analysis::fit_proportional(x, f1, f1_err));
  result["f1_power_law"] = fit_json(analysis::fit_line(log_a, log_f1, log_f1_err));
  result["omega_max_vs_amplitude"] = fit_json(analysis::fit_proportional(a_mm, wmax, wmax_err));
  result["fitted"] = {{"f1_points", f1.size()}, {"omega_max_points", wmax.size()}};
  result["note"] = fmt::format(
      "f1_vs_theory: f1 = slope * sqrt(g/A)/(2 pi), 1 for the law; f1_power_law: ln f1 = intercept + "
      "slope ln(A/mm), -0.5 for the law; omega_max_vs_amplitude: omega_max = slope * A, slope = b in "
      "rad/s per mm, omega_max the largest mean of three neighbouring frequencies; {} of {} runs gave f1, {} gave omega_max",
      f1.size(), runs.size(), wmax.size());
  return result;
}

}  // namespace rheovane::daemon
