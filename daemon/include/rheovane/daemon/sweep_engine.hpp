#pragma once
// Runs one sweep at a time on its own thread: per point it sets the shaker and the motor,
// waits for the vane to settle (omega stationary, or the plan's settle time at most), opens the
// acquisition window for the dwell (ended early once omega's error is below a target, when
// asked), and closes it; the acquisition loop (acq_loop.hpp) reads the sensors, stores the
// window's samples and computes omega and the Delta Z spectrum as they stream in. After each
// point it publishes the running f1/f2; after the last it finds f1, f_max, f2.
// Whatever happens (abort, instrument error, exception), the rig is left safe: shaker off,
// motor off, and the run file is closed with its status. A transient instrument failure (late or
// lost reply, dropped connection) is retried a bounded number of times with the setpoint re-applied
// and read back; only a persistent one fails the run. The Supervisor (supervisor.hpp) steers it
// through SweepSupervision: it holds the sweep between points (pause, suspenders), interrupts a
// point (redone afterwards), and ends the run on a fault.
#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/daemon/interlocks.hpp"
#include "rheovane/daemon/run.hpp"
#include "rheovane/daemon/run_point_sink.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/hal/rig.hpp"

namespace rheovane::daemon {

struct Requester {
  std::string peer;
  std::string transport;
  std::string principal;  // from CallContext::principal: the token name, "" when none
};

// The sweep thread's side of the supervisor: what it reports and where it may be held. Called
// from the sweep thread only.
class SweepSupervision {
 public:
  virtual ~SweepSupervision() = default;
  virtual void on_armed(const std::string& run_id) = 0;  // the run's instruments are set up
  // True while the sweep must not start a point (paused, suspended).
  [[nodiscard]] virtual bool holding() const = 0;
  virtual void on_finishing(const RunRecord& run) = 0;  // the sweep has ended; the run is closing
  virtual void on_outputs_off() = 0;                    // the sweep switched the outputs off
  virtual void on_ended(const RunRecord& run) = 0;      // the run is closed, the rig off
};

class SweepEngine {
 public:
  using Notify = std::function<void(const std::string& method, const json& params)>;

  SweepEngine(hal::Rig& rig, RunStore& store, std::string scene, Notify notify,
              acq::LoopOptions acquisition = {});
  ~SweepEngine();  // aborts a running sweep and joins

  // The emulated rig's scene file text, stored in every run file with the scene's path.
  void set_scene_text(std::string text) { scene_text_ = std::move(text); }

  // Starts a sweep; returns the run id, or nullopt when one is already running.
  std::optional<std::string> start(const SweepPlan& plan, const Requester& who);
  // Requests an abort; false when no sweep is running. The sweep stops within one chunk.
  bool abort(const std::string& by = "");
  // Ends the run as faulted (an interlock tripped): the point and the run carry `fault`.
  bool fault(const json& fault);
  // Ends the current point at once; it is kept as "discarded" and redone when the sweep goes on.
  void interrupt_point(const std::string& why);
  // Installs the supervisor (before the first start).
  void set_supervision(SweepSupervision* s) { supervision_ = s; }
  // The lock every instrument command takes (the supervisor's readbacks and safe-off too), and
  // the setpoint last commanded (read it under that lock, with the readbacks).
  std::timed_mutex& instrument_mutex() { return rig_mutex_; }
  [[nodiscard]] Setpoint commanded_setpoint() const { return setpoint_; }
  // Shaker off, motor off, now (takes the instrument lock): what an interlock trip does first.
  hal::Outcome safe_off_now();
  // Waits for the running sweep (if any) to end.
  void join();

  [[nodiscard]] bool running() const { return running_.load(); }
  [[nodiscard]] json status() const;
  // The current or last run, with points, while it is in memory.
  [[nodiscard]] std::optional<json> current_run(const std::string& id) const;
  // The acquisition loop (counters, live publisher).
  acq::AcquisitionLoop& acquisition() { return *loop_; }

 private:
  void run_sweep(RunRecord run);
  // Fills the point's summary and its window's analysis (nullopt when that did not complete);
  // false when the point has no window to store (none opened, or given up).
  bool acquire_point(const RunRecord& run, int index, int repeat, double f_hz, PointSummary& sm,
                     std::optional<acq::PointAnalysis>& window);
  void publish_live_point(const RunRecord& run, const PointSummary& done);
  // Safe-off, transitions, the file; false when a storage write is still under way (the writer
  // must then stay alive and the file stays .part).
  bool finish_run(RunRecord& run, RunWriter* writer);
  void publish(const RunRecord& run);
  [[nodiscard]] RunRecord durable_snapshot() const;  // under state_mutex_
  bool check(const hal::Outcome& o, const std::string& instrument, const std::string& what, std::string& error);
  // Sets the shaker and the motor for a point, retrying transient failures; false with sm failed.
  bool apply_setpoints(const RunRecord& run, double f_hz, PointSummary& sm);
  bool try_setpoints(const SweepPlan& plan, double f_hz, bool verify, hal::Status& status, std::string& error);
  // Runs the plan's points in order, redoing interrupted ones, holding while the supervisor says so.
  // Each point's summary goes to `sink` before the point is released to the loop's storage.
  void run_points(RunRecord& run, RunPointSink& sink);
  bool hold_between_points();
  void close_as_requested(RunRecord& run);
  hal::Outcome safe_off_locked();  // with rig_mutex_ held
  void mark_interrupted(PointSummary& sm);
  [[nodiscard]] bool stop_point() const { return abort_ || interrupt_; }

  hal::Rig& rig_;
  RunStore& store_;
  acq::LoopOptions acq_options_;
  std::unique_ptr<acq::AcquisitionLoop> loop_;
  std::size_t points_sent_to_storage_ = 0;
  std::string scene_;
  std::string scene_text_;
  Notify notify_;

  std::timed_mutex rig_mutex_;  // serialises instrument access between the sweep and the supervisor
  Setpoint setpoint_;           // guarded by rig_mutex_
  SweepSupervision* supervision_ = nullptr;
  mutable std::mutex state_mutex_;
  RunRecord snapshot_;     // points without their sample arrays
  json last_point_extra_;  // settle and dwell taken, drive phase: for the live point frame
  bool has_snapshot_ = false;
  std::size_t total_points_ = 0;
  std::atomic<bool> running_{false};
  std::atomic<bool> abort_{false};
  std::atomic<bool> interrupt_{false};
  std::mutex end_mutex_;  // guards the three below, set by the RPC and supervisor threads
  std::string ended_by_;
  std::string interrupt_why_;
  json fault_;
  std::thread worker_;
};

}  // namespace rheovane::daemon
