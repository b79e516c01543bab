#include "rheovane/daemon/adaptive_sweep.hpp"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "rheovane/analysis/transitions.hpp"

namespace rheovane::daemon {
namespace {

// The plan's frequencies, `repeats` passes over them.
class GridPoints final : public PointSource {
 public:
  explicit GridPoints(const SweepPlan& plan) : plan_(plan) {}
  std::optional<PlannedPoint> next() override {
    const std::size_t n = plan_.frequencies_hz.size();
    if (n == 0 || k_ >= n * static_cast<std::size_t>(std::max(plan_.repeats, 1))) return std::nullopt;
    const int repeat = static_cast<int>(k_ / n);
    PlannedPoint p{plan_.frequencies_hz[k_ % n], repeat, repeat == 0 ? "grid" : fmt::format("grid, pass {}", repeat + 1)};
    return p;
  }
  void record(const PointSummary&) override { ++k_; }
  [[nodiscard]] json outcome() const override { return nullptr; }

 private:
  SweepPlan plan_;
  std::size_t k_ = 0;
};

bool same_frequency(double a, double b) { return std::fabs(a - b) <= 1e-9 * std::max(1.0, std::fabs(a)); }

// The merged curve (one point per frequency) the decisions are taken on, with repeat counts.
struct Curve {
  std::vector<analysis::SweepPoint> points;
  std::vector<int> counts;
  std::size_t imax = 0;
};

Curve curve_of(const std::vector<analysis::SweepPoint>& raw) {
  Curve c;
  c.points = merge_repeats(raw);
  for (const auto& m : c.points) {
    c.counts.push_back(static_cast<int>(std::count_if(raw.begin(), raw.end(), [&](const analysis::SweepPoint& r) {
      return same_frequency(r.frequency_hz, m.frequency_hz);
    })));
  }
  for (std::size_t i = 1; i < c.points.size(); ++i)
    if (c.points[i].omega > c.points[c.imax].omega) c.imax = i;
  return c;
}

double round_hz(double f) { return std::round(f * 100.0) / 100.0; }

// A crossing of `level` = fraction x omega_max between points lo and hi: bisect its bracket
// while the bracket dominates its error, else repeat the point whose error moves it most.
struct Crossing {
  std::size_t lo = 0, hi = 0;
  double fraction = 0.0;
};

// Where a bracket's next point goes. The secant step puts it at the interpolated crossing moved
// by `reach` (a little under the tolerance) to the side that cuts off the larger part of the
// bracket: when the prediction holds, the next step closes the bracket to 2 x reach whatever its
// width, two points per target where bisection needs log2(width / tolerance). A prediction that
// failed (the bracket did not halve since this target's last step) falls back to bisection, so
// the worst case is bisection's plus one point.
struct BracketStep {
  double f = 0.0;
  bool secant = false;
};

BracketStep bracket_step(const analysis::SweepPoint& a, const analysis::SweepPoint& b, double level, double reach_hz,
                         bool bisect_only) {
  const double mid = 0.5 * (a.frequency_hz + b.frequency_hz), width = b.frequency_hz - a.frequency_hz;
  if (bisect_only || b.omega == a.omega || !(reach_hz > 0.0)) return {round_hz(mid), false};
  const double cross = std::clamp(a.frequency_hz + (level - a.omega) / (b.omega - a.omega) * width, a.frequency_hz,
                                  b.frequency_hz);
  const double f = cross < mid ? cross + reach_hz : cross - reach_hz;
  // Never within a sixteenth of the bracket of its ends: a point there would cut off almost nothing.
  const double margin = 0.0625 * width;
  return {round_hz(std::clamp(f, a.frequency_hz + margin, b.frequency_hz - margin)), true};
}

std::optional<PlannedPoint> refine_crossing(const Curve& c, const Crossing& x, TransitionTarget target, double error_hz,
                                            double tolerance_hz, std::optional<double> last_bracket_hz,
                                            std::optional<double>& bracket_hz, std::string& why) {
  const auto& a = c.points[x.lo];
  const auto& b = c.points[x.hi];
  const double half = 0.5 * (b.frequency_hz - a.frequency_hz);
  const double spread2 = std::max(0.0, error_hz * error_hz - half * half);
  const std::string name(to_string(target));
  if (half * half >= spread2) {
    // The half bracket that, with omega's spread, meets the tolerance, with a quarter to spare.
    const double reach = 0.75 * std::sqrt(std::max(0.0, tolerance_hz * tolerance_hz - spread2));
    const double level = x.fraction * c.points[c.imax].omega;
    const bool bisect_only = last_bracket_hz && 2.0 * half > 0.5 * *last_bracket_hz;
    const BracketStep step = bracket_step(a, b, level, reach, bisect_only);
    if (!same_frequency(step.f, a.frequency_hz) && !same_frequency(step.f, b.frequency_hz)) {
      bracket_hz = 2.0 * half;
      const std::string how = step.secant ? fmt::format("secant step {:.2f} Hz past the interpolated crossing", reach)
                                          : std::string("bisect");
      return PlannedPoint{step.f, 0, fmt::format("{} in the {} bracket [{:.2f}, {:.2f}] Hz (error {:.2f} Hz > tolerance {:.2f} Hz)",
                                                 how, name, a.frequency_hz, b.frequency_hz, error_hz, tolerance_hz)};
    }
  }
  // d f / d omega of the interpolated crossing, for each point it depends on.
  const double dw = b.omega - a.omega;
  if (dw == 0.0) {
    why = fmt::format("omega is the same at both ends of the {} bracket [{:.2f}, {:.2f}] Hz", name, a.frequency_hz,
                      b.frequency_hz);
    return std::nullopt;
  }
  const double df = b.frequency_hz - a.frequency_hz, level = x.fraction * c.points[c.imax].omega;
  std::map<std::size_t, double> slope;
  slope[x.lo] += df * (level - b.omega) / (dw * dw);
  slope[x.hi] += -df * (level - a.omega) / (dw * dw);
  slope[c.imax] += x.fraction * df / dw;
  std::optional<std::size_t> best;
  double best_gain = 0.0;
  for (const auto& [i, d] : slope) {
    if (c.counts[i] >= AdaptivePoints::max_repeats) continue;
    const double contribution = d * c.points[i].omega_err;
    const double gain = contribution * contribution / (c.counts[i] + 1.0);
    if (gain > best_gain) {
      best_gain = gain;
      best = i;
    }
  }
  if (!best) {
    why = fmt::format("{} error {:.2f} Hz stays above the tolerance {:.2f} Hz with the points it depends on measured {} "
                      "times: omega's noise there (or a transition wider than the tolerance) limits it",
                      name, error_hz, tolerance_hz, AdaptivePoints::max_repeats);
    return std::nullopt;
  }
  const auto& p = c.points[*best];
  const char* role = *best == c.imax ? "omega_max, which sets the threshold" : "a bracket end";
  return PlannedPoint{p.frequency_hz, c.counts[*best],
                      fmt::format("repeat {:.2f} Hz ({}) for {}: omega's noise dominates its error {:.2f} Hz > tolerance "
                                  "{:.2f} Hz",
                                  p.frequency_hz, role, name, error_hz, tolerance_hz)};
}

// f_max: bisect the wider side of the maximum until the spacing is within the tolerance; a
// maximum flat within omega's noise over more than twice the tolerance is not defined to it.
std::optional<PlannedPoint> refine_maximum(const Curve& c, double error_hz, double tolerance_hz, std::string& why,
                                           bool& flat) {
  const std::size_t i = c.imax, n = c.points.size();
  const double lo = i > 0 ? c.points[i].frequency_hz - c.points[i - 1].frequency_hz : 0.0;
  const double hi = i + 1 < n ? c.points[i + 1].frequency_hz - c.points[i].frequency_hz : 0.0;
  if (error_hz > tolerance_hz) {
    const std::size_t j = hi >= lo ? i + 1 : i - 1;
    const double f = round_hz(0.5 * (c.points[i].frequency_hz + c.points[j].frequency_hz));
    return PlannedPoint{f, 0, fmt::format("bisect beside the maximum at {:.2f} Hz (f_max spacing error {:.2f} Hz > "
                                          "tolerance {:.2f} Hz)",
                                          c.points[i].frequency_hz, error_hz, tolerance_hz)};
  }
  const auto& m = c.points[i];
  auto level = [&](std::size_t k) { return m.omega - 2.0 * std::hypot(m.omega_err, c.points[k].omega_err); };
  std::size_t first = i, last = i;
  while (first > 0 && c.points[first - 1].omega >= level(first - 1)) --first;
  while (last + 1 < n && c.points[last + 1].omega >= level(last + 1)) ++last;
  const double width = c.points[last].frequency_hz - c.points[first].frequency_hz;
  flat = 0.5 * width > tolerance_hz;
  if (flat) {
    why = fmt::format("the maximum is flat within omega's noise (2 sigma) from {:.2f} to {:.2f} Hz: f_max is not "
                      "defined to +-{:.2f} Hz",
                      c.points[first].frequency_hz, c.points[last].frequency_hz, tolerance_hz);
  }
  return std::nullopt;
}

}  // namespace

std::string_view to_string(TargetStatus s) {
  switch (s) {
    case TargetStatus::found: return "found";
    case TargetStatus::refining: return "refining";
    case TargetStatus::not_found: return "not_found";
    case TargetStatus::noise_limited: return "noise_limited";
  }
  return "invalid";
}

std::string_view to_string(AdaptiveStop s) {
  switch (s) {
    case AdaptiveStop::none: return "none";
    case AdaptiveStop::tolerance: return "tolerance";
    case AdaptiveStop::not_found: return "not_found";
    case AdaptiveStop::noise_limited: return "noise_limited";
    case AdaptiveStop::point_budget: return "point_budget";
    case AdaptiveStop::time_budget: return "time_budget";
  }
  return "invalid";
}

std::size_t planned_points(const SweepPlan& plan) {
  if (plan.adaptive) return static_cast<std::size_t>(std::max(plan.adaptive->max_points, 0));
  return plan.frequencies_hz.size() * static_cast<std::size_t>(std::max(plan.repeats, 1));
}

std::unique_ptr<PointSource> make_point_source(const SweepPlan& plan) {
  if (plan.adaptive) return std::make_unique<AdaptivePoints>(plan);
  return std::make_unique<GridPoints>(plan);
}

AdaptivePoints::AdaptivePoints(const SweepPlan& plan) : plan_(plan), coarse_(plan.frequencies_hz) {}

void AdaptivePoints::record(const PointSummary& point) {
  ++points_;
  rig_s_ += std::max(0.0, point.settle_taken_s) + std::max(0.0, point.dwell_taken_s);
  if (point.omega_ok && point.status == PointStatus::ok) curve_.push_back(point);
}

std::vector<analysis::SweepPoint> AdaptivePoints::raw_points() const {
  std::vector<analysis::SweepPoint> raw;
  for (const auto& p : curve_) raw.push_back({p.frequency_hz, p.omega, p.omega_err});
  return raw;
}

// A coarse pass in which nothing moved may have stepped over a peak narrower than its spacing:
// the midpoints between its frequencies are measured once before the plan says "not found".
bool AdaptivePoints::add_midpoints() {
  std::vector<double> sorted = coarse_;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t i = 1; i < sorted.size(); ++i) {
    const double f = round_hz(0.5 * (sorted[i - 1] + sorted[i]));
    if (!same_frequency(f, sorted[i - 1]) && !same_frequency(f, sorted[i])) {
      coarse_.push_back(f);
      ++second_pass_;
    }
  }
  return second_pass_ > 0;
}

std::optional<double> AdaptivePoints::last_bracket(TransitionTarget t) const {
  const auto it = last_bracket_hz_.find(t);
  if (it == last_bracket_hz_.end()) return std::nullopt;
  return it->second;
}

int AdaptivePoints::repeats_at(double f_hz) const {
  return static_cast<int>(
      std::count_if(curve_.begin(), curve_.end(), [&](const PointSummary& p) { return same_frequency(p.frequency_hz, f_hz); }));
}

double AdaptivePoints::mean_point_s() const {
  if (points_ == 0) return std::max(0.0, plan_.settle_s) + std::max(0.0, plan_.dwell_s);
  return rig_s_ / static_cast<double>(points_);
}

std::optional<PlannedPoint> AdaptivePoints::stop(AdaptiveStop why, std::string detail) {
  stop_ = why;
  stop_detail_ = std::move(detail);
  return std::nullopt;
}

std::vector<AdaptivePoints::Verdict> AdaptivePoints::verdicts() const {
  const std::vector<analysis::SweepPoint> raw = raw_points();
  return verdicts_on(raw, plan_transitions(raw, plan_));
}

std::vector<AdaptivePoints::Verdict> AdaptivePoints::verdicts_on(const std::vector<analysis::SweepPoint>& raw,
                                                                 const analysis::Transitions& tr) const {
  const Curve c = curve_of(raw);
  std::vector<Verdict> out;
  for (const auto& spec : plan_.adaptive->targets) {
    Verdict v;
    v.target = spec.target;
    v.tolerance_hz = spec.tolerance_hz;
    const std::size_t n = c.points.size();
    if (!tr.moving) {
      v.status = TargetStatus::not_found;
      v.why = tr.note;
    } else if (spec.target == TransitionTarget::f1) {
      if (!tr.f1_hz) {
        v.status = TargetStatus::not_found;
        v.why = fmt::format("omega is above the onset threshold from the lowest frequency ({:.2f} Hz) on: f1 is below "
                            "the sweep; start it lower",
                            c.points.front().frequency_hz);
      } else {
        v.value_hz = tr.f1_hz;
        v.error_hz = tr.f1_err_hz;
        std::size_t below = 0;
        for (std::size_t i = 0; i < c.imax; ++i)
          if (c.points[i].omega < tr.onset_omega) below = i;
        if (*v.error_hz > spec.tolerance_hz) {
          v.proposal = refine_crossing(c, {below, below + 1, tr.onset_omega / tr.omega_max}, spec.target, *v.error_hz,
                                       spec.tolerance_hz, last_bracket(spec.target), v.bracket_hz, v.why);
        }
      }
    } else if (spec.target == TransitionTarget::f2) {
      if (!tr.f2_hz) {
        v.status = TargetStatus::not_found;
        v.why = fmt::format("omega never falls below {} omega_max up to the highest frequency ({:.2f} Hz): f2 is above "
                            "the sweep; stop it higher",
                            plan_.recovery_fraction, c.points.back().frequency_hz);
      } else {
        v.value_hz = tr.f2_hz;
        v.error_hz = tr.f2_err_hz;
        std::size_t after = c.imax + 1;
        while (after + 1 < n && !(c.points[after].omega < tr.recovery_omega)) ++after;
        if (*v.error_hz > spec.tolerance_hz) {
          v.proposal = refine_crossing(c, {after - 1, after, plan_.recovery_fraction}, spec.target, *v.error_hz,
                                       spec.tolerance_hz, last_bracket(spec.target), v.bracket_hz, v.why);
        }
      }
    } else {
      v.value_hz = tr.f_max_hz;
      v.error_hz = tr.f_max_err_hz;
      bool flat = false;
      v.proposal = refine_maximum(c, v.error_hz.value_or(0.0), spec.tolerance_hz, v.why, flat);
      if (flat) v.status = TargetStatus::noise_limited;
    }
    if (v.status == TargetStatus::refining && !v.proposal) {
      v.status = v.why.empty() ? TargetStatus::found : TargetStatus::noise_limited;
    }
    if (v.proposal) v.proposal->repeat = repeats_at(v.proposal->frequency_hz);
    out.push_back(std::move(v));
  }
  return out;
}

std::optional<PlannedPoint> AdaptivePoints::next() {
  if (stop_ != AdaptiveStop::none) return std::nullopt;
  const AdaptiveSpec& spec = *plan_.adaptive;
  if (points_ >= static_cast<std::size_t>(spec.max_points)) {
    return stop(AdaptiveStop::point_budget, fmt::format("the point budget ({} points) is spent", spec.max_points));
  }
  if (spec.max_minutes > 0.0 && rig_s_ + mean_point_s() > spec.max_minutes * 60.0) {
    return stop(AdaptiveStop::time_budget,
                fmt::format("the rig-time budget ({} min) would be exceeded by another point ({:.1f} s taken, {:.1f} s "
                            "per point)",
                            spec.max_minutes, rig_s_, mean_point_s()));
  }
  if (coarse_next_ < coarse_.size()) {
    const double f = coarse_[coarse_next_++];
    const std::size_t first = second_pass_ ? coarse_.size() - second_pass_ : 0;
    return PlannedPoint{f, repeats_at(f),
                        second_pass_ ? fmt::format("coarse pass 2 (midpoints: nothing moved in the first), {} of {}",
                                                   coarse_next_ - first, second_pass_)
                                     : fmt::format("coarse pass, {} of {}", coarse_next_, coarse_.size())};
  }
  const std::vector<analysis::SweepPoint> raw = raw_points();
  const analysis::Transitions tr = plan_transitions(raw, plan_);
  if (second_pass_ == 0 && !tr.moving && add_midpoints()) return next();
  const std::vector<Verdict> vs = verdicts_on(raw, tr);
  const Verdict* pick = nullptr;
  bool any_unfound = false, any_noisy = false;
  for (const auto& v : vs) {
    any_unfound = any_unfound || v.status == TargetStatus::not_found;
    any_noisy = any_noisy || v.status == TargetStatus::noise_limited;
    if (v.status != TargetStatus::refining) continue;
    if (!pick || *v.error_hz / v.tolerance_hz > *pick->error_hz / pick->tolerance_hz) pick = &v;
  }
  if (pick) {
    if (pick->bracket_hz) last_bracket_hz_[pick->target] = *pick->bracket_hz;
    return pick->proposal;
  }
  if (any_unfound) return stop(AdaptiveStop::not_found, "a target was not found in the sweep's range (see its 'why')");
  if (any_noisy) return stop(AdaptiveStop::noise_limited, "a target's error cannot be brought within its tolerance (see its 'why')");
  return stop(AdaptiveStop::tolerance, "every target is within its tolerance");
}

json AdaptivePoints::outcome() const {
  json targets = json::array();
  for (const auto& v : verdicts()) {
    json t = {{"target", std::string(to_string(v.target))},
              {"status", std::string(to_string(v.status))},
              {"tolerance_hz", v.tolerance_hz},
              {"value_hz", v.value_hz ? json(*v.value_hz) : json(nullptr)},
              {"error_hz", v.error_hz ? json(*v.error_hz) : json(nullptr)}};
    if (!v.why.empty() && v.status != TargetStatus::refining) t["why"] = v.why;
    targets.push_back(std::move(t));
  }
  return {{"stopped", std::string(to_string(stop_))},
          {"why", stop_ == AdaptiveStop::none ? std::string("the run ended before the adaptive plan stopped") : stop_detail_},
          {"points", points_},
          {"rig_time_s", rig_s_},
          {"targets", std::move(targets)}};
}

}  // namespace rheovane::daemon
