#pragma once
// Runs one sweep at a time on its own thread: per point it sets the shaker and the motor,
// waits for the vane to settle (omega stationary, or the plan's settle time at most), opens the
// acquisition window for the dwell (ended early once omega's error is below a target, when
// asked), and closes it; the acquisition loop (acq_loop.hpp) reads the sensors, stores the
// window's samples and computes omega and the Delta Z spectrum as they stream in. After each
// point it publishes the running f1/f2; after the last it finds f1, f_max, f2.
// Whatever happens (abort, instrument error, exception), the rig is left safe: shaker off,
// motor off, and the run file is closed with its status.
#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/daemon/run.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/hal/rig.hpp"

namespace rheovane::daemon {

struct Requester {
  std::string peer;
  std::string transport;
};

class SweepEngine {
 public:
  using Notify = std::function<void(const std::string& method, const json& params)>;

  SweepEngine(hal::Rig& rig, RunStore& store, std::string scene, Notify notify,
              acq::LoopOptions acquisition = {});
  ~SweepEngine();  // aborts a running sweep and joins

  // Starts a sweep; returns the run id, or nullopt when one is already running.
  std::optional<std::string> start(const SweepPlan& plan, const Requester& who);
  // Requests an abort; false when no sweep is running. The sweep stops within one chunk.
  bool abort();
  // Waits for the running sweep (if any) to end.
  void join();

  [[nodiscard]] bool running() const { return running_.load(); }
  [[nodiscard]] json status() const;
  // The current or last run, with points, while it is in memory.
  [[nodiscard]] std::optional<json> current_run(const std::string& id) const;
  // Instrument readbacks, taken under the rig lock (short).
  [[nodiscard]] json rig_status();
  // The acquisition loop (counters, live publisher).
  acq::AcquisitionLoop& acquisition() { return *loop_; }

 private:
  void run_sweep(RunRecord run);
  // Fills the point's summary and spectrum; false when no acquisition window was opened.
  bool acquire_point(const RunRecord& run, int index, int repeat, double f_hz, PointSummary& sm,
                     analysis::Spectrum& spectrum);
  void publish_live_point(const RunRecord& run, const PointSummary& done);
  // Safe-off, transitions, the file; false when a storage write is still under way (the writer
  // must then stay alive and the file stays .part).
  bool finish_run(RunRecord& run, RunWriter* writer);
  void publish(const RunRecord& run);
  [[nodiscard]] RunRecord durable_snapshot() const;  // under state_mutex_
  bool check(const hal::Outcome& o, const std::string& instrument, const std::string& what, std::string& error);

  hal::Rig& rig_;
  RunStore& store_;
  acq::LoopOptions acq_options_;
  std::unique_ptr<acq::AcquisitionLoop> loop_;
  std::size_t points_sent_to_storage_ = 0;
  std::string scene_;
  Notify notify_;

  std::mutex rig_mutex_;  // serialises instrument access between the sweep and rig.status
  mutable std::mutex state_mutex_;
  RunRecord snapshot_;     // points without their sample arrays
  json last_point_extra_;  // settle and dwell taken, drive phase: for the live point frame
  bool has_snapshot_ = false;
  std::size_t total_points_ = 0;
  std::atomic<bool> running_{false};
  std::atomic<bool> abort_{false};
  std::thread worker_;
};

}  // namespace rheovane::daemon
