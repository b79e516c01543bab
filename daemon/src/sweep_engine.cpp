#include "rheovane/daemon/sweep_engine.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/peaks.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

namespace rheovane::daemon {
namespace {

// Acquisition proceeds in chunks so an abort is honoured quickly and buffers stay small.
constexpr double acquisition_chunk_s = 0.1;

void drain(hal::SampleStream& stream, analysis::Series* into, std::size_t& invalid) {
  std::array<hal::Sample, 4096> buffer;
  for (;;) {
    const hal::ReadResult r = stream.read(buffer);
    if (into) {
      for (std::uint32_t i = 0; i < r.count; ++i) {
        into->t.push_back(buffer[i].t_s);
        into->v.push_back(buffer[i].value);
        into->valid.push_back(buffer[i].valid ? 1 : 0);
        if (!buffer[i].valid) ++invalid;
      }
    }
    if (!r.more) break;
  }
}

// Welch needs a uniform record: flagged samples are replaced by the last valid value (counted
// in the point's invalid_dz), and the rate comes from the timestamps themselves.
analysis::Spectrum dz_spectrum(const analysis::Series& dz, std::size_t nperseg) {
  std::vector<double> mm;
  mm.reserve(dz.size());
  double last = 0.0;
  bool have = false;
  for (std::size_t i = 0; i < dz.size(); ++i) {
    if (dz.is_valid(i) && std::isfinite(dz.v[i])) {
      last = dz.v[i] * 1e3;
      have = true;
    }
    if (have) mm.push_back(last);
  }
  if (mm.size() < 8 || dz.t.back() <= dz.t.front()) return {};
  analysis::WelchOptions o;
  o.fs = static_cast<double>(dz.size() - 1) / (dz.t.back() - dz.t.front());
  o.nperseg = std::min(nperseg, mm.size());
  return analysis::welch(mm, o);
}

}  // namespace

SweepEngine::SweepEngine(hal::Rig& rig, RunStore& store, std::string scene, Notify notify)
    : rig_(rig), store_(store), scene_(std::move(scene)), notify_(std::move(notify)) {}

SweepEngine::~SweepEngine() {
  abort();
  join();
}

std::optional<std::string> SweepEngine::start(const SweepPlan& plan, const Requester& who) {
  bool expected = false;
  if (!running_.compare_exchange_strong(expected, true)) return std::nullopt;
  join();  // reap the previous worker
  abort_ = false;
  RunRecord run;
  run.id = store_.new_run_id();
  run.plan = plan;
  run.scene = scene_;
  run.rig = rig_.description();
  run.requested_by = who.peer;
  run.requested_via = who.transport;
  run.start_time = utc_now_iso8601();
  run.f1_theory_hz = analysis::theory_f1_hz(plan.amplitude_m);
  {
    std::lock_guard lock(state_mutex_);
    snapshot_ = run;
    has_snapshot_ = true;
    total_points_ = plan.frequencies_hz.size() * static_cast<std::size_t>(plan.repeats);
  }
  const std::string id = run.id;
  worker_ = std::thread([this, run = std::move(run)]() mutable { run_sweep(std::move(run)); });
  return id;
}

bool SweepEngine::abort() {
  if (!running_) return false;
  abort_ = true;
  return true;
}

void SweepEngine::join() {
  if (worker_.joinable() && worker_.get_id() != std::this_thread::get_id()) worker_.join();
}

bool SweepEngine::check(hal::Status s, const std::string& instrument, const std::string& what, std::string& error) {
  if (s == hal::Status::ok) return true;
  error = instrument + ": " + what + " failed (" + std::string(hal::to_string(s)) + ")";
  return false;
}

PointResult SweepEngine::acquire_point(const RunRecord& run, int index, int repeat, double f_hz) {
  const SweepPlan& plan = run.plan;
  PointResult pt;
  PointSummary& sm = pt.summary;
  sm.index = index;
  sm.repeat = repeat;
  sm.frequency_hz = f_hz;
  hal::Clock& clock = rig_.clock();
  {
    std::lock_guard lock(rig_mutex_);
    std::string error;
    if (!check(rig_.shaker().set_sine(f_hz, plan.amplitude_m), rig_.shaker().name(), "set sine", error) ||
        !check(rig_.motor().set_voltage(plan.motor_voltage_v), rig_.motor().name(), "set voltage", error) ||
        !check(rig_.motor().set_output(true), rig_.motor().name(), "output on", error)) {
      sm.status = "failed";
      sm.message = error;
      return pt;
    }
  }
  // Settle, then throw away what arrived meanwhile: the point is the stationary state only.
  const double settle_end = clock.now_s() + plan.settle_s;
  while (clock.now_s() < settle_end && !abort_) clock.wait_until(std::min(settle_end, clock.now_s() + acquisition_chunk_s));
  std::size_t ignored = 0;
  drain(rig_.angle(), nullptr, ignored);
  drain(rig_.displacement(), nullptr, ignored);

  sm.acq_start_s = clock.now_s();
  const double end = sm.acq_start_s + plan.dwell_s;
  while (clock.now_s() < end && !abort_) {
    clock.wait_until(std::min(end, clock.now_s() + acquisition_chunk_s));
    drain(rig_.angle(), &pt.theta, sm.invalid_theta);
    drain(rig_.displacement(), &pt.dz, sm.invalid_dz);
  }
  if (abort_) {
    sm.status = "aborted";
    sm.message = "sweep aborted during this point";
  }
  sm.theta_count = pt.theta.size();
  sm.dz_count = pt.dz.size();
  const analysis::OmegaEstimate w = analysis::estimate_omega(pt.theta);
  sm.omega_ok = w.ok;
  sm.omega = w.omega_rad_s;
  sm.omega_err = w.stderr_rad_s;
  sm.stalled = w.stalled;
  if (!w.ok && sm.status == "ok") {
    sm.status = "failed";
    sm.message = "too few valid angle samples (" + std::to_string(pt.theta.size() - sm.invalid_theta) + ") for omega";
  }
  pt.spectrum = dz_spectrum(pt.dz, plan.psd_nperseg);
  if (!pt.spectrum.frequency_hz.empty()) {
    sm.period_doubling_index = analysis::find_drive_peaks(pt.spectrum, f_hz).period_doubling_index;
  }
  return pt;
}

void SweepEngine::publish(const RunRecord& run) {
  std::lock_guard lock(state_mutex_);
  snapshot_.state = run.state;
  snapshot_.message = run.message;
  snapshot_.end_time = run.end_time;
  snapshot_.transitions = run.transitions;
  snapshot_.file = run.file;
  snapshot_.points.clear();
  snapshot_.points = run.points;
}

void SweepEngine::finish_run(RunRecord& run, RunWriter* writer) {
  {
    std::lock_guard lock(rig_mutex_);
    const hal::Outcome off = rig_.safe_off_all();
    if (!off.ok()) {
      spdlog::error("safe-off incomplete: {}", off.message);
      run.message += (run.message.empty() ? "" : "; ") + ("safe-off incomplete: " + off.message);
    }
  }
  std::vector<analysis::SweepPoint> curve;
  for (const auto& p : run.points) {
    if (p.omega_ok && p.status != "failed") curve.push_back({p.frequency_hz, p.omega, p.omega_err});
  }
  analysis::TransitionOptions topt;
  topt.recovery_fraction = run.plan.recovery_fraction;
  run.transitions = analysis::detect_transitions(curve, topt);
  for (auto& p : run.points) {
    p.regime = p.omega_ok ? analysis::to_string(analysis::classify_point(p.frequency_hz, p.omega, run.transitions)) : "";
  }
  run.end_time = utc_now_iso8601();
  if (writer) {
    try {
      run.file = writer->finish(run).string();
    } catch (const std::exception& e) {
      run.state = "failed";
      run.message += std::string("; storage: ") + e.what() + " (partial data kept in " + writer->partial_path().string() + ")";
    }
  }
  publish(run);
}

void SweepEngine::run_sweep(RunRecord run) {
  spdlog::info("run {}: sweep of {} points x {} repeats, A = {} mm, material {}", run.id, run.plan.frequencies_hz.size(),
               run.plan.repeats, run.plan.amplitude_m * 1e3, run.plan.material);
  notify_("sweep.started", run_summary_json(run, false));
  std::unique_ptr<RunWriter> writer;
  try {
    writer = std::make_unique<RunWriter>(store_.directory(), run);
    {
      std::lock_guard lock(rig_mutex_);
      std::string error;
      if (!check(rig_.motor().set_current_limit(run.plan.motor_current_limit_a), rig_.motor().name(),
                 "set current limit", error)) {
        throw std::runtime_error(error);
      }
    }
    int index = 0;
    for (int repeat = 0; repeat < run.plan.repeats && !abort_; ++repeat) {
      for (double f : run.plan.frequencies_hz) {
        if (abort_) break;
        const PointResult pt = acquire_point(run, index++, repeat, f);
        writer->add_point(pt);
        run.points.push_back(pt.summary);
        const PointSummary& done = run.points.back();
        publish(run);
        notify_("sweep.progress", {{"run_id", run.id},
                                   {"done", run.points.size()},
                                   {"total", total_points_},
                                   {"point", point_summary_json(done)}});
        if (done.status == "failed") throw std::runtime_error(done.message);
      }
    }
    run.state = abort_ ? "aborted" : "complete";
    if (abort_) run.message = "aborted on request";
  } catch (const std::exception& e) {
    run.state = "failed";
    run.message = e.what();
    spdlog::error("run {} failed: {}", run.id, e.what());
  }
  finish_run(run, writer.get());
  spdlog::info("run {} {}: {}", run.id, run.state, run.file);
  notify_("sweep.finished", run_summary_json(run, true));
  running_ = false;
}

json SweepEngine::status() const {
  std::lock_guard lock(state_mutex_);
  json j = {{"state", running_ ? "running" : "idle"}};
  if (has_snapshot_) {
    j["run"] = run_summary_json(snapshot_, true);
    j["progress"] = {{"done", snapshot_.points.size()}, {"total", total_points_}};
  }
  return j;
}

std::optional<json> SweepEngine::current_run(const std::string& id) const {
  std::lock_guard lock(state_mutex_);
  if (!has_snapshot_ || snapshot_.id != id) return std::nullopt;
  return run_summary_json(snapshot_, true);
}

json SweepEngine::rig_status() {
  std::lock_guard lock(rig_mutex_);
  hal::ShakerReadback sh;
  hal::MotorReadback mo;
  const hal::Status ss = rig_.shaker().readback(sh);
  const hal::Status ms = rig_.motor().measure(mo);
  return {{"description", rig_.description()},
          {"clock", {{"now_s", rig_.clock().now_s()}, {"simulated", rig_.clock().is_simulated()}}},
          {"shaker",
           {{"name", rig_.shaker().name()},
            {"endpoint", rig_.shaker().endpoint()},
            {"status", std::string(hal::to_string(ss))},
            {"output_on", sh.output_on},
            {"frequency_hz", sh.frequency_hz},
            {"amplitude_mm", sh.amplitude_m * 1e3}}},
          {"motor",
           {{"name", rig_.motor().name()},
            {"endpoint", rig_.motor().endpoint()},
            {"status", std::string(hal::to_string(ms))},
            {"output_on", mo.output_on},
            {"voltage_v", mo.voltage_v},
            {"current_a", mo.current_a}}},
          {"encoder",
           {{"name", rig_.angle().name()},
            {"endpoint", rig_.angle().endpoint()},
            {"rate_hz", rig_.angle().nominal_rate_hz()},
            {"resolution_rad", rig_.angle().resolution_rad()}}},
          {"laser",
           {{"name", rig_.displacement().name()},
            {"endpoint", rig_.displacement().endpoint()},
            {"rate_hz", rig_.displacement().nominal_rate_hz()},
            {"resolution_m", rig_.displacement().resolution_m()}}},
          {"sweep_running", running_.load()}};
}

}  // namespace rheovane::daemon
