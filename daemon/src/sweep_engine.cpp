#include "rheovane/daemon/sweep_engine.hpp"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/daemon/adaptive_sweep.hpp"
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
// Transient instrument faults (a late or lost reply, a dropped connection that the driver
// re-opens) get this many attempts, `retry_backoff` times the attempt apart; a refusal
// (out_of_range) is final at once.
constexpr int setpoint_attempts = 3;
constexpr auto retry_backoff = std::chrono::milliseconds(150);
// While held (paused, suspended) the sweep looks at the supervisor this often.
constexpr auto hold_poll = std::chrono::milliseconds(20);

// A point's omega belongs on the sweep's curve unless it failed or was discarded (and redone).
bool on_curve(const PointSummary& p) {
  return p.omega_ok && p.status != PointStatus::failed && p.status != PointStatus::discarded;
}

std::size_t points_done(const RunRecord& r) {
  return static_cast<std::size_t>(std::count_if(r.points.begin(), r.points.end(),
                                                [](const PointSummary& p) { return p.status != PointStatus::discarded; }));
}

bool transient(hal::Status s) {
  return s == hal::Status::timeout || s == hal::Status::not_connected || s == hal::Status::error;
}

bool same_setpoint(const hal::ShakerReadback& r, double f_hz, double a_m) {
  return std::abs(r.frequency_hz - f_hz) <= 1e-6 * std::max(1.0, f_hz) && std::abs(r.amplitude_m - a_m) <= 0.02 * a_m &&
         r.output_on;
}

// After an abort the run must end within 1 s: the aborted point's window gets this long to be
// analysed (else it is stored without its samples), the completed points this long to be written.
constexpr auto abort_point_wait = std::chrono::milliseconds(250);
constexpr auto abort_storage_wait = std::chrono::milliseconds(300);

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
  interrupt_ = false;
  {
    std::lock_guard lock(end_mutex_);
    ended_by_.clear();
    fault_ = nullptr;
  }
  RunRecord run;
  run.id = store_.new_run_id();
  run.plan = plan;
  run.scene = scene_;
  run.scene_text = scene_text_;
  run.rig = rig_.description();
  run.requested_by = who.peer;
  run.requested_via = who.transport;
  run.started_by = who.principal;
  run.start_time = utc_now_iso8601();
  run.f1_theory_hz = analysis::theory_f1_hz(plan.amplitude_m);
  {
    std::lock_guard lock(state_mutex_);
    snapshot_ = run;
    has_snapshot_ = true;
    total_points_ = planned_points(plan);
  }
  const std::string id = run.id;
  worker_ = std::thread([this, run = std::move(run)]() mutable { run_sweep(std::move(run)); });
  return id;
}

bool SweepEngine::abort(const std::string& by) {
  if (!running_) return false;
  {
    std::lock_guard lock(end_mutex_);
    if (!abort_) ended_by_ = by;
  }
  abort_ = true;
  return true;
}

bool SweepEngine::fault(const json& fault) {
  if (!running_) return false;
  {
    std::lock_guard lock(end_mutex_);
    if (fault_.is_null()) fault_ = fault;
  }
  abort_ = true;
  return true;
}

void SweepEngine::interrupt_point(const std::string& why) {
  {
    std::lock_guard lock(end_mutex_);
    interrupt_why_ = why;
  }
  interrupt_ = true;
}

hal::Outcome SweepEngine::safe_off_locked() {
  const hal::Outcome off = rig_.safe_off_all();
  setpoint_ = Setpoint{};
  setpoint_.settled = off.ok();
  return off;
}

hal::Outcome SweepEngine::safe_off_now() {
  std::lock_guard lock(rig_mutex_);
  return safe_off_locked();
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

bool SweepEngine::try_setpoints(const SweepPlan& plan, double f_hz, bool verify, hal::Status& status, std::string& error) {
  std::lock_guard lock(rig_mutex_);
  auto step = [&](const hal::Outcome& o, const std::string& who, const char* what) {
    status = o.status;
    return check(o, who, what, error);
  };
  // The intent is recorded first; a failed command leaves it unsettled (the instrument may or may
  // not have applied it), so the supervisor does not hold the readback against it meanwhile.
  setpoint_ = {true, f_hz, plan.amplitude_m, true, false};
  if (!step(rig_.shaker().set_sine(f_hz, plan.amplitude_m), rig_.shaker().name(), "set sine") ||
      !step(rig_.motor().set_voltage(plan.motor_voltage_v), rig_.motor().name(), "set voltage") ||
      !step(rig_.motor().set_output(true), rig_.motor().name(), "output on")) {
    return false;
  }
  // After a retry (a reconnect, perhaps to a power-cycled generator) read back what it now does.
  hal::ShakerReadback rb;
  if (verify && !step(rig_.shaker().readback(rb), rig_.shaker().name(), "read back")) return false;
  if (verify && !same_setpoint(rb, f_hz, plan.amplitude_m)) {
    status = hal::Status::error;
    error = fmt::format("{}: read back {} Hz, {} mm, output {} after setting {} Hz, {} mm", rig_.shaker().name(),
                        rb.frequency_hz, rb.amplitude_m * 1e3, rb.output_on ? "on" : "off", f_hz, plan.amplitude_m * 1e3);
    return false;
  }
  setpoint_.settled = true;
  return true;
}

bool SweepEngine::apply_setpoints(const RunRecord& run, double f_hz, PointSummary& sm) {
  std::string retried;
  for (int attempt = 1;; ++attempt) {
    hal::Status status = hal::Status::ok;
    std::string error;
    if (try_setpoints(run.plan, f_hz, attempt > 1, status, error)) {
      sm.message = retried;
      return true;
    }
    if (!transient(status) || attempt >= setpoint_attempts || abort_) {
      sm.status = PointStatus::failed;
      sm.message = retried.empty() ? error : error + " (" + retried + ")";
      return false;
    }
    ++sm.retries;
    retried += fmt::format("{}{}", retried.empty() ? "retried: " : "; ", error);
    spdlog::warn("run {} point {}: {}; retrying ({} of {})", run.id, sm.index, error, attempt, setpoint_attempts - 1);
    notify_("sweep.retry", {{"run_id", run.id}, {"point", sm.index}, {"frequency_hz", f_hz}, {"attempt", attempt},
                            {"of", setpoint_attempts - 1}, {"error", error}});
    const auto until = std::chrono::steady_clock::now() + retry_backoff * attempt;
    while (!abort_ && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(hold_poll);
  }
}

void SweepEngine::mark_interrupted(PointSummary& sm) {
  std::lock_guard lock(end_mutex_);
  sm.status = PointStatus::discarded;
  sm.message = "interrupted (" + interrupt_why_ + "): discarded, redone when the sweep goes on";
}

bool SweepEngine::hold_between_points() {
  if (!supervision_ || !supervision_->holding()) return !abort_;
  {
    std::lock_guard lock(rig_mutex_);
    if (const hal::Outcome off = safe_off_locked(); !off.ok()) spdlog::error("safe-off while held: {}", off.message);
  }
  supervision_->on_outputs_off();
  hal::Clock& clock = rig_.clock();
  while (!abort_ && supervision_->holding()) {
    // In emulation time moves only when the sweep moves it: let it pass (outputs off), so the
    // sensors keep streaming and a suspender's condition can clear.
    if (clock.is_simulated()) clock.wait_until(clock.now_s() + acquisition_chunk_s);
    // Outside any window: the consumers take (and drop) these samples, so no ring fills meanwhile.
    loop_->set_horizon(clock.now_s());
    std::this_thread::sleep_for(hold_poll);
  }
  return !abort_;
}

bool SweepEngine::acquire_point(const RunRecord& run, int index, int repeat, double f_hz, PointSummary& sm,
                                std::optional<acq::PointAnalysis>& window) {
  const SweepPlan& plan = run.plan;
  sm.index = index;
  sm.repeat = repeat;
  sm.frequency_hz = f_hz;
  hal::Clock& clock = rig_.clock();
  if (!apply_setpoints(run, f_hz, sm)) return false;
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
  while (!stop_point() && t < t_max) {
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
  while (!stop_point() && t < end) {
    t = advance(std::min(end, t + acquisition_chunk_s));
    if (so.target_stderr_rad_s > 0.0 && t < end && t - sm.acq_start_s >= so.min_dwell_s) {
      const analysis::OmegaEstimate w = loop.wait_live(t - theta_lag, live_wait).window_omega;
      if (w.ok && (w.stderr_converged || !so.early_end_needs_converged) && w.stderr_rad_s < so.target_stderr_rad_s) break;
    }
  }
  loop.close_window(index, t);
  if (abort_) {
    sm.status = PointStatus::aborted;
    sm.message = "sweep aborted during this point";
  } else if (interrupt_) {
    mark_interrupted(sm);
  }
  // Each consumer closes the window once it sees a sample stamped after it; in emulation time
  // moves only when the sweep moves it, so move it on a little (at the old setpoints, outside
  // any window) until those samples exist.
  std::optional<acq::PointAnalysis> a;
  auto deadline = std::chrono::steady_clock::now() + point_wait;
  const double min_rate = std::max(1e-3, std::min(rig_.angle().nominal_rate_hz(), rig_.displacement().nominal_rate_hz()));
  if (clock.is_simulated()) t = advance(t + 2.0 / min_rate);
  while (!(a = loop.wait_point(index, std::chrono::milliseconds(20))) && std::chrono::steady_clock::now() < deadline) {
    // An interrupted point (pause now, a suspender) is discarded: it waits no longer than an aborted one.
    if (stop_point()) deadline = std::min(deadline, std::chrono::steady_clock::now() + abort_point_wait);
    if (clock.is_simulated()) t = advance(t + acquisition_chunk_s);
  }
  if (!a && abort_) {
    sm.status = PointStatus::aborted;
    sm.message = "sweep aborted before this point's samples were analysed; they are not stored";
    return false;
  }
  if (!a && interrupt_) {
    sm.message += "; its samples were not analysed and are not stored";
    return false;
  }
  if (!a) {
    sm.status = PointStatus::failed;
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
  if (!w.ok && sm.status == PointStatus::ok) {
    sm.status = PointStatus::failed;
    sm.message = "too few valid angle samples (" + std::to_string(sm.theta_count - sm.invalid_theta) + ") for omega";
  }
  if (!a->spectrum.frequency_hz.empty()) {
    sm.period_doubling_index = analysis::find_drive_peaks(a->spectrum, f_hz).period_doubling_index;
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
  window = std::move(a);
  return true;
}

// The point's regime and the sweep's running f1/f2, from the points so far.
void SweepEngine::publish_live_point(const RunRecord& run, const PointSummary& done) {
  std::vector<analysis::SweepPoint> curve;
  for (const auto& p : run.points) {
    if (on_curve(p)) curve.push_back({p.frequency_hz, p.omega, p.omega_err});
  }
  const analysis::Transitions tr = plan_transitions(curve, run.plan);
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
                               {"done", points_done(run)},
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
  snapshot_.fault = run.fault;
  snapshot_.ended_by = run.ended_by;
  snapshot_.adaptive = run.adaptive;
  snapshot_.points.clear();
  snapshot_.points = run.points;
}

bool SweepEngine::finish_run(RunRecord& run, RunWriter* writer) {
  // The rig first: nothing below (waiting for storage, the file) may delay making it safe.
  {
    std::lock_guard lock(rig_mutex_);
    const hal::Outcome off = safe_off_locked();
    if (supervision_) supervision_->on_outputs_off();
    if (!off.ok()) {
      spdlog::error("safe-off incomplete: {}", off.message);
      run.message += (run.message.empty() ? "" : "; ") + ("safe-off incomplete: " + off.message);
    }
  }
  std::vector<analysis::SweepPoint> curve;
  for (const auto& p : run.points) {
    if (on_curve(p)) curve.push_back({p.frequency_hz, p.omega, p.omega_err});
  }
  run.transitions = plan_transitions(curve, run.plan);
  if (!run.adaptive.is_null()) {
    // The note says why the adaptive plan stopped, so the run file says it with the transitions.
    const std::string why = "adaptive: stopped (" + run.adaptive.value("stopped", std::string()) + "): " +
                            run.adaptive.value("why", std::string());
    run.transitions.note = run.transitions.note.empty() ? why : why + "; " + run.transitions.note;
  }
  for (auto& p : run.points) {
    p.regime = p.omega_ok ? analysis::to_string(analysis::classify_point(p.frequency_hz, p.omega, run.transitions)) : "";
  }
  run.end_time = utc_now_iso8601();
  // Storage never drops: every point handed to it is written before the file is closed.
  if (!loop_->end_run(points_sent_to_storage_, abort_ ? abort_storage_wait : storage_wait)) {
    run.state = RunState::failed;
    run.message += std::string(run.message.empty() ? "" : "; ") + "storage: only " +
                   std::to_string(loop_->points_stored()) + " of " + std::to_string(points_sent_to_storage_) +
                   " points written in time";
  }
  if (const std::string e = loop_->storage_error(); !e.empty()) {
    run.state = RunState::failed;
    run.message += std::string(run.message.empty() ? "" : "; ") + "storage: " + e;
  }
  if (writer && loop_->sink_in_use()) {
    // The storage thread is still inside a write: closing the file now would close it under that
    // write. Leave it as .part, report, and keep the writer alive (see run_sweep).
    run.state = RunState::failed;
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
      run.state = RunState::failed;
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
  std::unique_ptr<RunPointSink> sink;
  points_sent_to_storage_ = 0;
  loop_->set_idle(false);
  try {
    writer = std::make_unique<RunWriter>(store_.directory(), run);
    sink = std::make_unique<RunPointSink>([w = writer.get()](const PointResult& p) { w->add_point(p); });
    loop_->begin_run(sink.get(), run.plan.psd_nperseg, acq_options_.settle);
    {
      std::lock_guard lock(rig_mutex_);
      std::string error;
      if (!check(rig_.motor().set_current_limit(run.plan.motor_current_limit_a), rig_.motor().name(),
                 "set current limit", error)) {
        throw std::runtime_error(error);
      }
    }
    if (supervision_) supervision_->on_armed(run.id);
    run_points(run, *sink);
    run.state = abort_ ? RunState::aborted : RunState::complete;
    if (abort_) run.message = "aborted on request";
  } catch (const std::exception& e) {
    run.state = RunState::failed;
    run.message = e.what();
    spdlog::error("run {} failed: {}", run.id, e.what());
  }
  close_as_requested(run);
  if (supervision_) supervision_->on_finishing(run);
  if (!finish_run(run, writer.get())) {
    // A write stuck in the storage thread still uses them: freeing them would pull them from under
    // it. Leaking one writer is the safe side of that choice.
    (void)writer.release();
    (void)sink.release();
  }
  loop_->set_idle(true);
  spdlog::info("run {} {}: {}", run.id, to_string(run.state), run.file);
  notify_("sweep.finished", run_summary_json(run, true));
  running_ = false;
  if (supervision_) supervision_->on_ended(run);
}

// Who ended the run and why: a fault outranks whatever the sweep concluded on its own.
void SweepEngine::close_as_requested(RunRecord& run) {
  std::lock_guard lock(end_mutex_);
  run.ended_by = ended_by_;
  if (fault_.is_null()) return;
  run.state = RunState::faulted;
  run.fault = fault_;
  run.message = "interlock " + fault_.value("interlock", std::string()) + " tripped: " + fault_.value("detail", std::string()) +
                "; the rig was switched off; call rig.reset before the next run";
  for (auto& p : run.points) {
    if (p.status == PointStatus::aborted) {
      p.status = PointStatus::faulted;
      p.message = run.message;
    }
  }
}

void SweepEngine::run_points(RunRecord& run, RunPointSink& sink) {
  const std::unique_ptr<PointSource> source = make_point_source(run.plan);
  int index = 0;
  std::optional<PlannedPoint> next = source->next();
  while (next && !abort_) {
    if (!hold_between_points()) break;
    interrupt_ = false;
    // The supervisor sets its state before it interrupts: one that came between the hold and the
    // reset above is seen here, one after it is seen by the point.
    if (supervision_ && supervision_->holding()) continue;
    PointSummary sm;
    std::optional<acq::PointAnalysis> window;
    const bool has_window = acquire_point(run, index++, next->repeat, next->frequency_hz, sm, window);
    sm.reason = next->reason;
    sink.expect(sm);
    loop_->store_point(sm.index, std::move(window), has_window);
    ++points_sent_to_storage_;
    run.points.push_back(sm);
    const PointSummary& done = run.points.back();
    publish(run);
    notify_("sweep.progress",
            {{"run_id", run.id}, {"done", points_done(run)}, {"total", total_points_}, {"point", point_summary_json(done)}});
    publish_live_point(run, done);
    if (done.status != PointStatus::discarded) source->record(done);
    if (done.status == PointStatus::failed || !loop_->storage_error().empty()) {
      run.adaptive = source->outcome();
      if (done.status == PointStatus::failed) throw std::runtime_error(done.message);
      throw std::runtime_error("storage: " + loop_->storage_error());
    }
    // A discarded point is redone: the source hears only of points that count.
    if (done.status != PointStatus::discarded) next = source->next();
  }
  run.adaptive = source->outcome();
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
    j["progress"] = {{"done", points_done(run)}, {"total", total_points_}};
  }
  return j;
}

std::optional<json> SweepEngine::current_run(const std::string& id) const {
  std::lock_guard lock(state_mutex_);
  if (!has_snapshot_ || snapshot_.id != id) return std::nullopt;
  return run_summary_json(durable_snapshot(), true);
}

}  // namespace rheovane::daemon
