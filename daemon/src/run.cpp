#include "rheovane/daemon/run.hpp"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <ctime>
#include <stdexcept>
#include <utility>

namespace rheovane::daemon {
namespace {

// Every name in one table per enum, in the enum's order: the only place the names are spelled.
constexpr std::array<std::pair<PointStatus, std::string_view>, 5> point_status_names{{
    {PointStatus::ok, "ok"},
    {PointStatus::failed, "failed"},
    {PointStatus::aborted, "aborted"},
    {PointStatus::faulted, "faulted"},
    {PointStatus::discarded, "discarded"},
}};
constexpr std::array<std::pair<RunState, std::string_view>, 6> run_state_names{{
    {RunState::running, "running"},
    {RunState::complete, "complete"},
    {RunState::aborted, "aborted"},
    {RunState::failed, "failed"},
    {RunState::faulted, "faulted"},
    {RunState::interrupted, "interrupted"},
}};

template <typename E, std::size_t N>
std::string_view name_of(const std::array<std::pair<E, std::string_view>, N>& names, E e) {
  for (const auto& [value, name] : names)
    if (value == e) return name;
  return "invalid";  // only an enum value cast from an out-of-range integer gets here
}

template <typename E, std::size_t N>
std::optional<E> value_of(const std::array<std::pair<E, std::string_view>, N>& names, std::string_view name) {
  for (const auto& [value, n] : names)
    if (n == name) return value;
  return std::nullopt;
}

template <typename E, std::size_t N>
std::string known_names(const std::array<std::pair<E, std::string_view>, N>& names) {
  std::string out;
  for (const auto& entry : names) out += (out.empty() ? "" : ", ") + std::string(entry.second);
  return out;
}

std::string unknown_name_message(std::string_view what, std::string_view name, const std::string& known) {
  return fmt::format("unknown {} '{}' (known: {}); written by another version of rheovane?", what, name, known);
}

json optional_number(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

// JSON has no NaN: a NaN is written as null and read back as NaN.
json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double number_or_nan(const json& j, const char* key) {
  const auto it = j.find(key);
  return (it == j.end() || !it->is_number()) ? std::numeric_limits<double>::quiet_NaN() : it->get<double>();
}

constexpr std::array<std::pair<TransitionTarget, std::string_view>, 3> target_names{{
    {TransitionTarget::f1, "f1"},
    {TransitionTarget::f_max, "f_max"},
    {TransitionTarget::f2, "f2"},
}};

json adaptive_to_json(const AdaptiveSpec& a) {
  json targets = json::array(), tolerance = json::object();
  for (const auto& t : a.targets) {
    targets.push_back(std::string(to_string(t.target)));
    tolerance[std::string(to_string(t.target))] = t.tolerance_hz;
  }
  json j = {{"targets", targets}, {"tolerance_hz", tolerance}, {"max_points", a.max_points}};
  if (a.max_minutes > 0.0) j["max_minutes"] = a.max_minutes;
  return j;
}

// Reads what adaptive_to_json wrote (a run file, a journal): names it does not know are skipped,
// since the plan was validated when the run started.
AdaptiveSpec adaptive_from_json(const json& j) {
  AdaptiveSpec a;
  const json tolerance = j.value("tolerance_hz", json::object());
  for (const auto& name : j.value("targets", json::array())) {
    if (!name.is_string()) continue;
    const auto t = parse_transition_target(name.get<std::string>());
    if (!t) continue;
    const double tol = tolerance.is_number() ? tolerance.get<double>() : tolerance.value(name.get<std::string>(), 0.0);
    a.targets.push_back({*t, tol});
  }
  a.max_points = j.value("max_points", a.max_points);
  a.max_minutes = j.value("max_minutes", 0.0);
  return a;
}

}  // namespace

std::string_view to_string(TransitionTarget t) { return name_of(target_names, t); }
std::optional<TransitionTarget> parse_transition_target(std::string_view name) { return value_of(target_names, name); }
std::string transition_target_names() { return known_names(target_names); }

SweepPlan plan_from_json(const json& j) {
  SweepPlan p;
  p.material = j.value("material", p.material);
  p.amplitude_m = j.value("amplitude_mm", p.amplitude_m * 1e3) * 1e-3;
  p.frequencies_hz = j.value("frequencies_hz", p.frequencies_hz);
  p.dwell_s = j.value("dwell_s", p.dwell_s);
  p.settle_s = j.value("settle_s", p.settle_s);
  p.repeats = j.value("repeats", p.repeats);
  p.motor_voltage_v = j.value("motor_voltage_v", p.motor_voltage_v);
  p.motor_current_limit_a = j.value("motor_current_limit_a", p.motor_current_limit_a);
  p.recovery_fraction = j.value("recovery_fraction", p.recovery_fraction);
  p.psd_nperseg = j.value("psd_nperseg", p.psd_nperseg);
  if (const auto it = j.find("adaptive"); it != j.end() && it->is_object()) p.adaptive = adaptive_from_json(*it);
  return p;
}

std::string_view to_string(PointStatus s) { return name_of(point_status_names, s); }
std::string_view to_string(RunState s) { return name_of(run_state_names, s); }
std::optional<PointStatus> parse_point_status(std::string_view name) { return value_of(point_status_names, name); }
std::optional<RunState> parse_run_state(std::string_view name) { return value_of(run_state_names, name); }

PointStatus require_point_status(std::string_view name, std::string_view where) {
  if (const auto s = parse_point_status(name)) return *s;
  throw std::runtime_error(
      fmt::format("{}: {}", where, unknown_name_message("point status", name, known_names(point_status_names))));
}

RunState require_run_state(std::string_view name, std::string_view where) {
  if (const auto s = parse_run_state(name)) return *s;
  throw std::runtime_error(
      fmt::format("{}: {}", where, unknown_name_message("run state", name, known_names(run_state_names))));
}

void to_json(json& j, PointStatus s) { j = std::string(to_string(s)); }
void to_json(json& j, RunState s) { j = std::string(to_string(s)); }

void from_json(const json& j, PointStatus& s) {
  const std::string name = j.get<std::string>();
  const auto v = parse_point_status(name);
  if (!v) {
    throw json::other_error::create(501, unknown_name_message("point status", name, known_names(point_status_names)),
                                    &j);
  }
  s = *v;
}

void from_json(const json& j, RunState& s) {
  const std::string name = j.get<std::string>();
  const auto v = parse_run_state(name);
  if (!v) {
    throw json::other_error::create(501, unknown_name_message("run state", name, known_names(run_state_names)), &j);
  }
  s = *v;
}

json plan_to_json(const SweepPlan& p) {
  json j = {{"material", p.material},
          {"amplitude_mm", p.amplitude_m * 1e3},
          {"frequencies_hz", p.frequencies_hz},
          {"dwell_s", p.dwell_s},
          {"settle_s", p.settle_s},
          {"repeats", p.repeats},
          {"motor_voltage_v", p.motor_voltage_v},
          {"motor_current_limit_a", p.motor_current_limit_a},
          {"recovery_fraction", p.recovery_fraction},
          {"psd_nperseg", p.psd_nperseg}};
  if (p.adaptive) j["adaptive"] = adaptive_to_json(*p.adaptive);
  return j;
}

json point_summary_json(const PointSummary& p) {
  return {{"index", p.index},
          {"repeat", p.repeat},
          {"frequency_hz", p.frequency_hz},
          {"status", p.status},
          {"message", p.message},
          {"retries", p.retries},
          {"reason", p.reason},
          {"omega_rad_s", p.omega_ok ? json(p.omega) : json(nullptr)},
          {"omega_err_rad_s", p.omega_ok ? json(p.omega_err) : json(nullptr)},
          {"stalled", p.stalled},
          {"regime", p.regime},
          {"period_doubling_index", p.period_doubling_index},
          {"settle_taken_s", p.settle_taken_s},
          {"dwell_taken_s", p.dwell_taken_s},
          {"drive_phase_rad", std::isfinite(p.drive_phase_rad) ? json(p.drive_phase_rad) : json(nullptr)},
          {"drive_amplitude_mm", std::isfinite(p.drive_amplitude_m) ? json(p.drive_amplitude_m * 1e3) : json(nullptr)},
          {"theta_samples", p.theta_count},
          {"dz_samples", p.dz_count},
          {"invalid_theta", p.invalid_theta},
          {"invalid_dz", p.invalid_dz},
          {"lost_theta", p.lost_theta},
          {"lost_dz", p.lost_dz}};
}

json transitions_json(const RunRecord& r) {
  const auto& t = r.transitions;
  return {{"moving", t.moving},
          {"omega_max_rad_s", t.omega_max},
          {"omega_max_err_rad_s", t.omega_max_err},
          {"f1_hz", optional_number(t.f1_hz)},
          {"f1_err_hz", optional_number(t.f1_err_hz)},
          {"f_max_hz", optional_number(t.f_max_hz)},
          {"f2_hz", optional_number(t.f2_hz)},
          {"f2_err_hz", optional_number(t.f2_err_hz)},
          {"f1_theory_hz", r.f1_theory_hz},
          {"note", t.note}};
}

json run_summary_json(const RunRecord& r, bool with_points) {
  json j = {{"id", r.id},
            {"state", r.state},
            {"message", r.message},
            {"plan", plan_to_json(r.plan)},
            {"scene", r.scene},
            {"rig", r.rig},
            {"requested_by", r.requested_by},
            {"requested_via", r.requested_via},
            {"started_by", r.started_by},
            {"ended_by", r.ended_by},
            {"start_time", r.start_time},
            {"end_time", r.end_time},
            {"points_done", r.points.size()},
            {"file", r.file}};
  if (!r.fault.is_null()) j["fault"] = r.fault;
  if (!r.adaptive.is_null()) j["adaptive"] = r.adaptive;
  if (r.state != RunState::running) j["transitions"] = transitions_json(r);
  if (with_points) {
    json pts = json::array();
    for (const auto& p : r.points) pts.push_back(point_summary_json(p));
    j["points"] = std::move(pts);
  }
  return j;
}

json point_record_json(const PointSummary& p) {
  return {{"index", p.index},
          {"repeat", p.repeat},
          {"frequency_hz", p.frequency_hz},
          {"status", p.status},
          {"message", p.message},
          {"reason", p.reason},
          {"omega", finite_or_null(p.omega)},
          {"omega_err", finite_or_null(p.omega_err)},
          {"omega_ok", p.omega_ok},
          {"stalled", p.stalled},
          {"regime", p.regime},
          {"period_doubling_index", finite_or_null(p.period_doubling_index)},
          {"acq_start_s", p.acq_start_s},
          {"settle_taken_s", p.settle_taken_s},
          {"dwell_taken_s", p.dwell_taken_s},
          {"drive_phase_rad", finite_or_null(p.drive_phase_rad)},
          {"drive_amplitude_m", finite_or_null(p.drive_amplitude_m)},
          {"theta_count", p.theta_count},
          {"dz_count", p.dz_count},
          {"invalid_theta", p.invalid_theta},
          {"invalid_dz", p.invalid_dz},
          {"lost_theta", p.lost_theta},
          {"lost_dz", p.lost_dz}};
}

PointSummary point_record_from_json(const json& j) {
  PointSummary p;
  p.index = j.value("index", 0);
  p.repeat = j.value("repeat", 0);
  p.frequency_hz = j.value("frequency_hz", 0.0);
  if (const auto it = j.find("status"); it != j.end()) {
    p.status = require_point_status(it->is_string() ? it->get<std::string>() : it->dump(),
                                    fmt::format("point {}", p.index));
  }
  p.message = j.value("message", "");
  p.reason = j.value("reason", "");
  p.omega = number_or_nan(j, "omega");
  p.omega_err = number_or_nan(j, "omega_err");
  p.omega_ok = j.value("omega_ok", false);
  p.stalled = j.value("stalled", true);
  p.regime = j.value("regime", "");
  p.period_doubling_index = number_or_nan(j, "period_doubling_index");
  p.acq_start_s = j.value("acq_start_s", 0.0);
  p.settle_taken_s = j.value("settle_taken_s", 0.0);
  p.dwell_taken_s = j.value("dwell_taken_s", 0.0);
  p.drive_phase_rad = number_or_nan(j, "drive_phase_rad");
  p.drive_amplitude_m = number_or_nan(j, "drive_amplitude_m");
  p.theta_count = j.value("theta_count", std::size_t{0});
  p.dz_count = j.value("dz_count", std::size_t{0});
  p.invalid_theta = j.value("invalid_theta", std::size_t{0});
  p.invalid_dz = j.value("invalid_dz", std::size_t{0});
  p.lost_theta = j.value("lost_theta", std::size_t{0});
  p.lost_dz = j.value("lost_dz", std::size_t{0});
  return p;
}

json run_header_json(const RunRecord& r) {
  return {{"id", r.id},
          {"plan", plan_to_json(r.plan)},
          {"scene", r.scene},
          {"rig", r.rig},
          {"requested_by", r.requested_by},
          {"requested_via", r.requested_via},
          {"start_time", r.start_time},
          {"f1_theory_hz", r.f1_theory_hz}};
}

RunRecord run_header_from_json(const json& j) {
  RunRecord r;
  r.id = j.value("id", "");
  if (j.contains("plan") && j["plan"].is_object()) r.plan = plan_from_json(j["plan"]);
  r.scene = j.value("scene", "");
  r.rig = j.value("rig", "");
  r.requested_by = j.value("requested_by", "");
  r.requested_via = j.value("requested_via", "");
  r.start_time = j.value("start_time", "");
  r.f1_theory_hz = j.value("f1_theory_hz", 0.0);
  return r;
}

std::vector<analysis::SweepPoint> merge_repeats(std::vector<analysis::SweepPoint> points) {
  std::stable_sort(points.begin(), points.end(),
                   [](const analysis::SweepPoint& a, const analysis::SweepPoint& b) { return a.frequency_hz < b.frequency_hz; });
  std::vector<analysis::SweepPoint> out;
  for (std::size_t i = 0; i < points.size();) {
    std::size_t j = i;
    double sum = 0.0, e2 = 0.0;
    const double tol = 1e-9 * std::max(1.0, std::fabs(points[i].frequency_hz));
    for (; j < points.size() && std::fabs(points[j].frequency_hz - points[i].frequency_hz) <= tol; ++j) {
      sum += points[j].omega;
      e2 += points[j].omega_err * points[j].omega_err;
    }
    const double n = static_cast<double>(j - i), mean = sum / n;
    double err = std::sqrt(e2) / n;
    if (j - i >= 2) {
      double ss = 0.0;
      for (std::size_t k = i; k < j; ++k) ss += (points[k].omega - mean) * (points[k].omega - mean);
      err = std::max(err, std::sqrt(ss / (n - 1.0) / n));
    }
    out.push_back({points[i].frequency_hz, mean, err});
    i = j;
  }
  return out;
}

analysis::Transitions plan_transitions(const std::vector<analysis::SweepPoint>& curve, const SweepPlan& plan) {
  analysis::TransitionOptions options;
  options.recovery_fraction = plan.recovery_fraction;
  if (!plan.adaptive) return analysis::detect_transitions(curve, options);
  return analysis::detect_transitions(merge_repeats(curve), options);
}

void settle_transitions(RunRecord& r) {
  std::vector<analysis::SweepPoint> curve;
  for (const auto& p : r.points) {
    if (p.omega_ok && p.status != PointStatus::failed) curve.push_back({p.frequency_hz, p.omega, p.omega_err});
  }
  r.transitions = plan_transitions(curve, r.plan);
  for (auto& p : r.points) {
    p.regime = p.omega_ok ? analysis::to_string(analysis::classify_point(p.frequency_hz, p.omega, r.transitions)) : "";
  }
}

std::string utc_now_iso8601() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  // Milliseconds: two runs (or two points) within one second stay in order and apart.
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  char out[40];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms));
  return out;
}

}  // namespace rheovane::daemon
