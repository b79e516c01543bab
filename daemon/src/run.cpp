#include "rheovane/daemon/run.hpp"

#include <chrono>
#include <cmath>
#include <ctime>

namespace rheovane::daemon {
namespace {

json optional_number(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

}  // namespace

json plan_to_json(const SweepPlan& p) {
  return {{"material", p.material},
          {"amplitude_mm", p.amplitude_m * 1e3},
          {"frequencies_hz", p.frequencies_hz},
          {"dwell_s", p.dwell_s},
          {"settle_s", p.settle_s},
          {"repeats", p.repeats},
          {"motor_voltage_v", p.motor_voltage_v},
          {"motor_current_limit_a", p.motor_current_limit_a},
          {"recovery_fraction", p.recovery_fraction},
          {"psd_nperseg", p.psd_nperseg}};
}

json point_summary_json(const PointSummary& p) {
  return {{"index", p.index},
          {"repeat", p.repeat},
          {"frequency_hz", p.frequency_hz},
          {"status", p.status},
          {"message", p.message},
          {"retries", p.retries},
          {"omega_rad_s", p.omega_ok ? json(p.omega) : json(nullptr)},
          {"omega_err_rad_s", p.omega_ok ? json(p.omega_err) : json(nullptr)},
          {"stalled", p.stalled},
          {"regime", p.regime},
          {"period_doubling_index", p.period_doubling_index},
          {"settle_taken_s", p.settle_taken_s},
          {"dwell_taken_s", p.dwell_taken_s},
          {"drive_phase_rad", std::isfinite(p.drive_phase_rad) ? json(p.drive_phase_rad) : json(nullptr)},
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
  if (r.state != "running") j["transitions"] = transitions_json(r);
  if (with_points) {
    json pts = json::array();
    for (const auto& p : r.points) pts.push_back(point_summary_json(p));
    j["points"] = std::move(pts);
  }
  return j;
}

std::string utc_now_iso8601() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace rheovane::daemon
