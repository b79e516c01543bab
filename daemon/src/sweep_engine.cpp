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

// The sweep thread advances time (and, in emulation, the model) in chunks: an abort is honoured
// within one, and each chunk end moves the consumers' horizon, so on hardware it bounds the
// sample-to-storage latency the sweep adds.
constexpr double acquisition_chunk_s = 0.05;
// How long the sweep waits for the analysis thread to catch up before deciding on stale data.
constexpr auto live_wait = std::chrono::milliseconds(250);
constexpr auto point_wait = std::chrono::seconds(10);
constexpr auto storage_wait = std::chrono::seconds(60);
// After an abort the run must end within 1 s: the aborted point's window gets this long to be
// analysed (else it is stored without its samples), the completed points this long to be written.
constexpr auto abort_point_wait = std::chrono::milliseconds(250);
constexpr auto abort_storage_wait = std::chrono::milliseconds(300);

// The run file's writer as the acquisition loop's sink: the storage thread calls it.
class WriterSink final : public acq::PointSink {
 public:
  explicit WriterSink(RunWriter& w) : w_(w) {}
  void write_point(const PointResult& point) override { w_.add_point(point); }

 private:
  RunWriter& w_;
};

}  // namespace

SweepEngine::SweepEngine(hal::Rig& rig, RunStore& store, std::string scene, Notify notify, acq::LoopOptions acquisition)
    : rig_(rig), store_(store), acq_options_(std::move(acquisition)),
      loop_(std::make_unique<acq::AcquisitionLoop>(rig.clock(), rig.angle(), rig.displacement(), acq_options_)),
      scene_(std::move(scene)), notify_(std::move(notify)) {
  loop_->start();
  loop_->set_idle(true);
}

SweepEngine::~SweepEngine() {
  abort();
  join();
  loop_->stop();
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

bool SweepEngine::check(const hal::Outcome& o, const std::string& instrument, const std::string& what,
                        std::string& error) {
  if (o.ok()) return true;
  // The driver's message already names the instrument, its endpoint and what the device said:
  // it goes to the point, the run and the client unchanged. Only a driver that gave no detail
  // gets the generic line.
  error = o.message.empty() ? instrument + ": " + what + " failed (" + std::string(hal::to_string(o.status)) + ")"
                            : o.message;
  return false;
}

bool SweepEngine::acquire_point(const RunRecord& run, int index, int repeat, double f_hz, PointSummary& sm,
                                analysis::Spectrum& spectrum) {
  const SweepPlan& plan = run.plan;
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
      return false;
    }
  }
  acq::AcquisitionLoop& loop = *loop_;
  const acq::SettleOptions& so = acq_options_.settle;
  // A theta sample is due every period; the analysis has caught up with time t once it has
  // taken theta up to t minus (a little more than) one period.
  const double theta_lag = 1.5 / std::max(1e-3, rig_.angle().nominal_rate_hz());
  auto advance = [&](double to) {
    clock.wait_until(to);
    const double now = clock.now_s();
    loop.set_horizon(now);
    return now;
  };

  // Settle: the samples of this phase feed the stationarity test only.
  double t = clock.now_s();
  loop.begin_point(index, f_hz, t);
  loop.set_horizon(t);
  const double t_set = t, t_max = t_set + std::max(0.0, plan.settle_s);
  const double t_min = t_set + std::min(so.min_s, std::max(0.0, plan.settle_s));
  while (!abort_ && t < t_max) {
    t = advance(std::min(t_max, t + acquisition_chunk_s));
    if (so.stationary_test && t >= t_min && t < t_max && loop.wait_live(t - theta_lag, live_wait).stationary) break;
  }

  // Acquire: the window (acq_start_s, end] is cut out of both streams by every consumer alike.
  sm.acq_start_s = t;
  loop.open_window(index, t);
  const double end = t + plan.dwell_s;
  // With no early end, nothing can be decided before `end` but an abort: the consumers may take
  // the window's samples as they come (on hardware this keeps the chunk out of the latency).
  // An abort closes the window at once; in emulation no sample past it exists yet, on hardware
  // an aborted point may keep the few samples taken after the abort.
  if (so.target_stderr_rad_s <= 0.0) loop.set_horizon(end);
  while (!abort_ && t < end) {
    t = advance(std::min(end, t + acquisition_chunk_s));
    if (so.target_stderr_rad_s > 0.0 && t < end && t - sm.acq_start_s >= so.min_dwell_s) {
      const analysis::OmegaEstimate w = loop.wait_live(t - theta_lag, live_wait).window_omega;
      if (w.ok && (w.stderr_converged || !so.early_end_needs_converged) && w.stderr_rad_s < so.target_stderr_rad_s) break;
    }
  }
  loop.close_window(index, t);
  if (abort_) {
    sm.status = "aborted";
    sm.message = "sweep aborted during this point";
  }
  // Each consumer closes the window once it sees a sample stamped after it; in emulation time
  // moves only when the sweep moves it, so move it on a little (at the old setpoints, outside
  // any window) until those samples exist.
  std::optional<acq::PointAnalysis> a;
  auto deadline = std::chrono::steady_clock::now() + point_wait;
  const double min_rate = std::max(1e-3, std::min(rig_.angle().nominal_rate_hz(), rig_.displacement().nominal_rate_hz()));
  if (clock.is_simulated()) t = advance(t + 2.0 / min_rate);
  while (!(a = loop.wait_point(index, std::chrono::milliseconds(20))) && std::chrono::steady_clock::now() < deadline) {
    if (abort_) deadline = std::min(deadline, std::chrono::steady_clock::now() + abort_point_wait);
    if (clock.is_simulated()) t = advance(t + acquisition_chunk_s);
  }
  if (!a && abort_) {
    sm.status = "aborted";
    sm.message = "sweep aborted before this point's samples were analysed; they are not stored";
    return false;
  }
  if (!a) {
    sm.status = "failed";
    sm.message = "acquisition: the analysis of point " + std::to_string(index) + " did not complete within " +
                 std::to_string(point_wait.count()) + " s (acquisition counters: " + loop.counters_json().dump() + ")";
    return true;
  }
  sm.theta_count = a->theta_count;
  sm.dz_count = a->dz_count;
  sm.invalid_theta = a->invalid_theta;
  sm.invalid_dz = a->invalid_dz;
  sm.lost_theta = a->lost_theta;
  sm.lost_dz = a->lost_dz;
  const analysis::OmegaEstimate& w = a->omega;
  sm.omega_ok = w.ok;
  sm.omega = w.omega_rad_s;
  sm.omega_err = w.stderr_rad_s;
  sm.stalled = w.stalled;
  if (!w.ok && sm.status == "ok") {
    sm.status = "failed";
    sm.message = "too few valid angle samples (" + std::to_string(sm.theta_count - sm.invalid_theta) + ") for omega";
  }
  spectrum = a->spectrum;
  if (!spectrum.frequency_hz.empty()) {
    sm.period_doubling_index = analysis::find_drive_peaks(spectrum, f_hz).period_doubling_index;
  }
  sm.settle_taken_s = sm.acq_start_s - t_set;
  sm.dwell_taken_s = a->t1 - a->t0;
  sm.drive_phase_rad = a->drive_phase_rad;
  sm.drive_amplitude_m = a->drive_amplitude_m;
  {
    std::lock_guard lock(state_mutex_);
    last_point_extra_ = {{"settle_s", sm.acq_start_s - t_set},
                         {"dwell_s", a->t1 - a->t0},
                         {"drive_phase_rad", std::isfinite(a->drive_phase_rad) ? json(a->drive_phase_rad) : json(nullptr)},
                         {"drive_amplitude_mm", a->drive_amplitude_m * 1e3}};
  }
  return true;
}

// The point's regime and the sweep's running f1/f2, from the points so far.
void SweepEngine::publish_live_point(const RunRecord& run, const PointSummary& done) {
  std::vector<analysis::SweepPoint> curve;
  for (const auto& p : run.points) {
    if (p.omega_ok && p.status != "failed") curve.push_back({p.frequency_hz, p.omega, p.omega_err});
  }
  analysis::TransitionOptions topt;
  topt.recovery_fraction = run.plan.recovery_fraction;
  const analysis::Transitions tr = analysis::detect_transitions(curve, topt);
  json point = point_summary_json(done);
  point["regime"] = done.omega_ok ? analysis::to_string(analysis::classify_point(done.frequency_hz, done.omega, tr)) : "";
  {
    std::lock_guard lock(state_mutex_);
    point["acquisition"] = last_point_extra_;
  }
  loop_->publish_sweep_frame({"live.point", {{"run_id", run.id}, {"point", point}}});
  RunRecord partial;
  partial.transitions = tr;
  partial.f1_theory_hz = run.f1_theory_hz;
  loop_->publish_sweep_frame({"live.sweep",
                              {{"run_id", run.id},
                               {"done", run.points.size()},
                               {"total", total_points_},
                               {"transitions", transitions_json(partial)}}});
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

bool SweepEngine::finish_run(RunRecord& run, RunWriter* writer) {
  // The rig first: nothing below (waiting for storage, the file) may delay making it safe.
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
  // Storage never drops: every point handed to it is written before the file is closed.
  if (!loop_->end_run(points_sent_to_storage_, abort_ ? abort_storage_wait : storage_wait)) {
    run.state = "failed";
    run.message += std::string(run.message.empty() ? "" : "; ") + "storage: only " +
                   std::to_string(loop_->points_stored()) + " of " + std::to_string(points_sent_to_storage_) +
                   " points written in time";
  }
  if (const std::string e = loop_->storage_error(); !e.empty()) {
    run.state = "failed";
    run.message += std::string(run.message.empty() ? "" : "; ") + "storage: " + e;
  }
  if (writer && loop_->sink_in_use()) {
    // The storage thread is still inside a write: closing the file now would close it under that
    // write. Leave it as .part, report, and keep the writer alive (see run_sweep).
    run.state = "failed";
    run.message += std::string(run.message.empty() ? "" : "; ") + "storage: a write was still under way after " +
                   std::to_string(2 * storage_wait.count()) + " s; the file is left as " +
                   writer->partial_path().string();
    spdlog::error("run {}: storage write stuck; {} left open", run.id, writer->partial_path().string());
    publish(run);
    return false;
  }
  if (writer) {
    try {
      run.file = writer->finish(run).string();
    } catch (const std::exception& e) {
      run.state = "failed";
      run.message += std::string("; storage: ") + e.what() + " (partial data kept in " + writer->partial_path().string() + ")";
    }
  }
  publish(run);
  return true;
}

void SweepEngine::run_sweep(RunRecord run) {
  spdlog::info("run {}: sweep of {} points x {} repeats, A = {} mm, material {}", run.id, run.plan.frequencies_hz.size(),
               run.plan.repeats, run.plan.amplitude_m * 1e3, run.plan.material);
  notify_("sweep.started", run_summary_json(run, false));
  std::unique_ptr<RunWriter> writer;
  std::unique_ptr<WriterSink> sink;
  points_sent_to_storage_ = 0;
  loop_->set_idle(false);
  try {
    writer = std::make_unique<RunWriter>(store_.directory(), run);
    sink = std::make_unique<WriterSink>(*writer);
    loop_->begin_run(sink.get(), run.plan.psd_nperseg, acq_options_.settle);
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
        PointSummary sm;
        analysis::Spectrum spectrum;
        const bool has_window = acquire_point(run, index++, repeat, f, sm, spectrum);
        loop_->store_point(sm, spectrum, has_window);
        ++points_sent_to_storage_;
        run.points.push_back(sm);
        const PointSummary& done = run.points.back();
        publish(run);
        notify_("sweep.progress", {{"run_id", run.id},
                                   {"done", run.points.size()},
                                   {"total", total_points_},
                                   {"point", point_summary_json(done)}});
        publish_live_point(run, done);
        if (done.status == "failed") throw std::runtime_error(done.message);
        if (const std::string e = loop_->storage_error(); !e.empty()) throw std::runtime_error("storage: " + e);
      }
    }
    run.state = abort_ ? "aborted" : "complete";
    if (abort_) run.message = "aborted on request";
  } catch (const std::exception& e) {
    run.state = "failed";
    run.message = e.what();
    spdlog::error("run {} failed: {}", run.id, e.what());
  }
  if (!finish_run(run, writer.get())) {
    // A write stuck in the storage thread still uses them: freeing them would pull them from under
    // it. Leaking one writer is the safe side of that choice.
    (void)writer.release();
    (void)sink.release();
  }
  loop_->set_idle(true);
  spdlog::info("run {} {}: {}", run.id, run.state, run.file);
  notify_("sweep.finished", run_summary_json(run, true));
  running_ = false;
}

// While a sweep runs, a point counts as done once the storage thread has written it (journal
// synced, docs/SAFETY.md): a point reported done survives a kill -9 of the daemon.
RunRecord SweepEngine::durable_snapshot() const {
  RunRecord r = snapshot_;
  if (running_) r.points.resize(std::min<std::size_t>(r.points.size(), loop_->points_stored()));
  return r;
}

json SweepEngine::status() const {
  std::lock_guard lock(state_mutex_);
  json j = {{"state", running_ ? "running" : "idle"}, {"acquisition", loop_->counters_json()}};
  if (has_snapshot_) {
    const RunRecord run = durable_snapshot();
    j["run"] = run_summary_json(run, true);
    j["progress"] = {{"done", run.points.size()}, {"total", total_points_}};
  }
  return j;
}

std::optional<json> SweepEngine::current_run(const std::string& id) const {
  std::lock_guard lock(state_mutex_);
  if (!has_snapshot_ || snapshot_.id != id) return std::nullopt;
  return run_summary_json(durable_snapshot(), true);
}

json SweepEngine::rig_status() {
  std::lock_guard lock(rig_mutex_);
  hal::ShakerReadback sh;
  hal::MotorReadback mo;
  const hal::Outcome ss = rig_.shaker().readback(sh);
  const hal::Outcome ms = rig_.motor().measure(mo);
  return {{"description", rig_.description()},
          {"clock", {{"now_s", rig_.clock().now_s()}, {"simulated", rig_.clock().is_simulated()}}},
          {"shaker",
           {{"name", rig_.shaker().name()},
            {"endpoint", rig_.shaker().endpoint()},
            {"status", std::string(hal::to_string(ss.status))},
            {"message", ss.message},
            {"output_on", sh.output_on},
            {"frequency_hz", sh.frequency_hz},
            {"amplitude_mm", sh.amplitude_m * 1e3}}},
          {"motor",
           {{"name", rig_.motor().name()},
            {"endpoint", rig_.motor().endpoint()},
            {"status", std::string(hal::to_string(ms.status))},
            {"message", ms.message},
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
