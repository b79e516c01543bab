#include "rheovane/daemon/calibration.hpp"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <map>

#include "rheovane/daemon/api.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::json;
using jsonrpc::RpcError;
namespace code = jsonrpc::code;

// How long the calibration waits for its run: the plan's own length bounds it, this is a backstop.
constexpr auto run_wait_poll = std::chrono::milliseconds(50);

}  // namespace

namespace {

// Where the laser's sampling folds the plate's motion back onto the drive: at half the scan rate
// every sample sits at the same two phases (amplitude and phase cannot be told apart: 0.8 to 1.8
// times the true gain measured), at a third of it the second harmonic aliases onto f (500 Hz for
// 1500 Hz scans: 3 to 12 % high, measured), at a quarter the third harmonic does.
void refuse_aliased_frequency(double f, double scan_rate_hz) {
  if (!(scan_rate_hz > 0.0)) return;
  struct Fold {
    double divisor;
    const char* where;
    const char* why;
  };
  for (const Fold& fold : {Fold{2.0, "half (the Nyquist frequency)", "the lock-in cannot separate amplitude from phase"},
                           Fold{3.0, "a third", "the plate's second harmonic aliases onto the drive"},
                           Fold{4.0, "a quarter", "the plate's third harmonic aliases onto the drive"}}) {
    const double at = scan_rate_hz / fold.divisor;
    if (std::abs(f - at) < 0.02 * at) {
      throw RpcError(code::invalid_params,
                     fmt::format("invalid parameter 'frequencies_hz': {} Hz is at {} of the laser's {} Hz scan rate, "
                                 "where {}: leave it out (step around it) or scan the laser faster",
                                 f, fold.where, scan_rate_hz, fold.why));
    }
  }
}

}  // namespace

const std::vector<std::string>& calibration_param_names() {
  static const std::vector<std::string> names{"start_hz", "stop_hz", "step_hz",  "frequencies_hz",
                                              "amplitude_mm", "dwell_s", "settle_s", "repeats"};
  return names;
}

SweepPlan calibration_plan(const json& params, const DaemonConfig& config, const ShakerCalibrationSetup& setup,
                           CalibrationRequest& request) {
  if (!params.is_object()) {
    throw RpcError(code::invalid_params, "calibration.start takes named parameters, e.g. {\"start_hz\": 50, \"stop_hz\": 800, "
                                         "\"step_hz\": 50}");
  }
  // The frequencies and their checks are sweep.start's; the vane stays off, the amplitude is small.
  json sweep = json::object();
  for (const std::string& key : calibration_param_names()) {
    if (params.contains(key)) sweep[key] = params[key];
  }
  if (!sweep.contains("amplitude_mm")) sweep["amplitude_mm"] = request.amplitude_mm;
  if (!sweep.contains("dwell_s")) sweep["dwell_s"] = request.dwell_s;
  if (!sweep.contains("settle_s")) sweep["settle_s"] = request.settle_s;
  if (!sweep.contains("repeats")) sweep["repeats"] = request.repeats;
  sweep["motor_voltage_v"] = 0.0;
  SweepPlan plan = parse_sweep_params(sweep, config);
  const double lo = setup.driving.min_hz(), hi = setup.driving.max_hz();
  for (double f : plan.frequencies_hz) {
    if (f < lo || f > hi) {
      throw RpcError(code::invalid_params,
                     fmt::format("invalid parameter 'frequencies_hz': {} Hz is outside the table that drives the shaker "
                                 "({} to {} Hz, {}): a calibration can only measure where a Vpp is known",
                                 f, lo, hi, setup.origin));
    }
    refuse_aliased_frequency(f, setup.laser_rate_hz);
  }
  request.frequencies_hz = plan.frequencies_hz;
  request.amplitude_mm = plan.amplitude_m * 1e3;
  request.repeats = plan.repeats;
  return plan;
}

drivers::CalibrationFile calibration_from_points(const json& points, const ShakerCalibrationSetup& setup, double amplitude_mm,
                                                 const std::string& date) {
  // Gains per frequency, over the repeats.
  std::map<double, std::vector<double>> gains;
  for (const auto& p : points) {
    if (p.value("status", "") != "ok" || !p.value("drive_amplitude_mm", json()).is_number()) continue;
    const double f = p.value("frequency_hz", 0.0);
    const auto k = setup.driving.mm_per_vpp(f);
    if (!k) continue;
    const double vpp = amplitude_mm / *k;
    gains[f].push_back(p["drive_amplitude_mm"].get<double>() / vpp);
  }
  std::vector<drivers::CalibrationPoint> rows;
  for (const auto& [f, g] : gains) {
    double mean = 0.0;
    for (double x : g) mean += x;
    mean /= static_cast<double>(g.size());
    double ss = 0.0;
    for (double x : g) ss += (x - mean) * (x - mean);
    const double sem = g.size() >= 2 ? std::sqrt(ss / static_cast<double>(g.size() - 1) / static_cast<double>(g.size())) : 0.0;
    rows.push_back({f, mean, sem});
  }
  drivers::CalibrationFile file;
  file.table = drivers::CalibrationTable(rows);  // throws on an empty table: the run measured nothing
  file.date = date;
  file.method = fmt::format("vane off, {} mm commanded through {}; plate amplitude from the laser's lock-in on the drive "
                            "line; mean and standard error of {} repeats",
                            amplitude_mm, setup.origin, gains.empty() ? 0 : gains.begin()->second.size());
  return file;
}

Calibrator::Calibrator(std::optional<ShakerCalibrationSetup> setup, SweepEngine& engine, Supervisor& supervisor, Notify notify)
    : setup_(std::move(setup)), engine_(engine), supervisor_(supervisor), notify_(std::move(notify)) {}

Calibrator::~Calibrator() {
  stopping_ = true;
  if (worker_.joinable()) worker_.join();
}

json Calibrator::start(const json& params, const DaemonConfig& config, const Requester& who) {
  if (!setup_) {
    throw RpcError(code::invalid_params, "calibration.start: this rig has no function generator table to calibrate (the "
                                         "in-process emulation sets the plate's amplitude directly); on the lab rig name "
                                         "the table's file in the config's [rig.shaker] calibration_file, or run rheovaned "
                                         "on a wire scene");
  }
  CalibrationRequest request;
  const SweepPlan plan = calibration_plan(params, config, *setup_, request);
  std::string id;
  try {
    id = supervisor_.start_sweep(plan, who);
  } catch (const RigRefusal& e) {
    throw RpcError(e.code(), e.what());
  }
  if (worker_.joinable()) worker_.join();  // the previous calibration's waiter ended with its run
  {
    std::lock_guard lock(mutex_);
    last_ = {{"run_id", id}, {"state", "running"}, {"file", setup_->file.string()}};
  }
  worker_ = std::thread([this, id, a = request.amplitude_mm] { finish(id, a); });
  return {{"run_id", id}, {"points", request.frequencies_hz.size() * static_cast<std::size_t>(request.repeats)},
          {"file", setup_->file.string()}, {"driving_table", setup_->origin}};
}

void Calibrator::finish(const std::string& run_id, double amplitude_mm) {
  std::optional<json> run;
  for (;;) {
    run = engine_.current_run(run_id);
    if (!run || run->value("state", "running") != "running" || stopping_) break;
    std::this_thread::sleep_for(run_wait_poll);
  }
  json result = {{"run_id", run_id}, {"file", setup_->file.string()}};
  try {
    if (!run || run->value("state", "") != "complete") {
      throw std::runtime_error("the calibration run ended " + (run ? run->value("state", std::string("?")) : "unseen") +
                               ": no table written");
    }
    const drivers::CalibrationFile file = calibration_from_points(run->at("points"), *setup_, amplitude_mm, utc_now_iso8601());
    drivers::write_calibration_file(setup_->file, file);
    json rows = json::array();
    for (const auto& p : file.table.points()) rows.push_back({p.frequency_hz, p.mm_per_vpp, p.uncertainty_mm_per_vpp});
    result["state"] = "complete";
    result["points"] = rows;
    result["date"] = file.date;
    result["note"] = "rheovaned uses the new table from its next start";
    spdlog::info("shaker calibration written to {} ({} frequencies)", setup_->file.string(), rows.size());
  } catch (const std::exception& e) {
    result["state"] = "failed";
    result["message"] = e.what();
    spdlog::error("shaker calibration: {}", e.what());
  }
  {
    std::lock_guard lock(mutex_);
    last_ = result;
  }
  notify_("calibration.finished", result);
}

json Calibrator::status() const {
  std::lock_guard lock(mutex_);
  json j = last_.is_null() ? json{{"state", "none"}} : last_;
  if (setup_) {
    j["configured_file"] = setup_->file.string();
    j["driving_table"] = setup_->origin;
    j["covered_hz"] = {setup_->driving.min_hz(), setup_->driving.max_hz()};
  }
  return j;
}

}  // namespace rheovane::daemon
