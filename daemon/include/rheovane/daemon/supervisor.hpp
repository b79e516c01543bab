#pragma once
// The supervisor: the rig state machine (rig_state.hpp) with a thread of its own, between the
// RPC handlers and the sweep engine. Its thread, independent of the sweep's, polls the
// instruments' readbacks into a cache (rig.status answers from it, never touching an
// instrument), reads the acquisition loop's live monitor, and evaluates the interlocks and
// suspenders (interlocks.hpp) at >= 20 Hz. A trip switches the shaker and the motor off on that
// thread, ends the run as faulted with the interlock's name and values, and latches the fault
// until an operator's rig.reset. Every change of state is broadcast as "rig.state".
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rheovane/daemon/acq_monitor.hpp"
#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/interlocks.hpp"
#include "rheovane/daemon/rig_state.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/hal/rig.hpp"

namespace rheovane::daemon {

// JSON-RPC error code for a request the rig's state refuses (faulted, not paused, ...).
inline constexpr int rig_state_error = -32010;

struct SupervisorOptions {
  InterlockLimits limits;
  std::chrono::milliseconds period{20};           // interlock evaluation: 50 Hz
  std::chrono::milliseconds readback_period{50};  // instrument readbacks: 20 Hz
};

SupervisorOptions supervisor_options(const DaemonConfig& config);

// A refusal by the state machine, with the JSON-RPC code the API answers with.
class RigRefusal : public std::runtime_error {
 public:
  RigRefusal(int code, const std::string& what) : std::runtime_error(what), code_(code) {}
  [[nodiscard]] int code() const { return code_; }

 private:
  int code_;
};

class Supervisor final : public SweepSupervision {
 public:
  using Notify = SweepEngine::Notify;
  using LiveSource = std::function<acq::LiveMonitor()>;

  // live may be empty (no live data: the live-data interlocks stay unjudged).
  Supervisor(hal::Rig& rig, SweepEngine& engine, Notify notify, SupervisorOptions options, LiveSource live = {});
  ~Supervisor() override;  // stops the thread
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  void start();
  void stop();

  // --- RPC side: no instrument I/O, no instrument lock; refusals throw RigRefusal.
  std::string start_sweep(const SweepPlan& plan, const Requester& who);
  void abort(const std::string& by, const std::string& why);
  void pause(bool now, const std::string& by);
  void resume(const std::string& by);
  void reset(const std::string& by);
  // rig.status: the cached readbacks with their ages, the state, the interlocks.
  [[nodiscard]] json status() const;
  [[nodiscard]] RigState state() const;
  // Offers an event from outside the RPC (tests, the state's own sources).
  bool offer(RigEvent event, const std::string& reason);
  // Shutdown on a signal: ends the run through the state machine, waits for it, stops the thread.
  void shutdown(const std::string& why);

  // --- SweepSupervision (sweep thread).
  void on_armed(const std::string& run_id) override;
  [[nodiscard]] bool holding() const override;
  void on_finishing(const RunRecord& run) override;
  void on_outputs_off() override;
  void on_ended(const RunRecord& run) override;

 private:
  struct Stamp {
    double wall_s = 0.0;  // monotonic clock
    double rig_s = 0.0;   // the rig's clock (simulation time in emulation)
  };
  struct Readbacks {
    std::optional<hal::ShakerReadback> shaker;
    std::optional<hal::MotorReadback> motor;
    hal::Outcome shaker_status, motor_status;  // of the last poll
    Stamp shaker_answered, motor_answered;
    double polled = 0.0;  // wall
    Setpoint setpoint;
  };

  void main_loop();
  void poll_readbacks();
  void judge();
  InterlockInputs gather_inputs();
  void trip(const InterlockCheck& check);
  bool cache_fresh_trip();
  [[nodiscard]] Stamp stamp() const;
  [[nodiscard]] double age_s(const Stamp& since) const;
  // Carries out a transition's actions and broadcasts it; called without mutex_ held. safe_off:
  // hand the transition's safe-off to the supervisor thread (false: the caller did it).
  void act(const RigTransition& t, bool safe_off);
  std::optional<RigTransition> offer_locked(RigEvent event, const std::string& reason, std::string* refusal);
  json readbacks_json() const;

  hal::Rig& rig_;
  // Read once: an emulated rig answers description() under the lock its model steps under, and
  // rig.status (answered on an I/O thread) waited up to 36 ms for it (docs/performance/rpc.md).
  const std::string description_;
  SweepEngine& engine_;
  Notify notify_;
  SupervisorOptions options_;
  LiveSource live_;

  mutable std::mutex mutex_;  // guards everything below (never held during instrument I/O)
  RigStateMachine machine_;
  Readbacks cache_;
  std::optional<acq::LiveMonitor> live_snapshot_;
  Stamp live_changed_;
  std::optional<double> active_since_;  // rig time the current run went live (running or suspended)
  double last_safe_off_at_ = -1.0;
  std::vector<InterlockCheck> checks_;
  SuspenderTimer suspender_;
  std::string suspend_reason_;
  json last_trip_;
  std::string run_id_;

  std::atomic<bool> stop_{false};
  std::atomic<bool> safe_off_requested_{false};
  std::atomic<bool> poll_requested_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::thread thread_;
};

}  // namespace rheovane::daemon
