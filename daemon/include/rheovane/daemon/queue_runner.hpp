#pragma once
// Works through the plan queue on a thread of its own, one plan at a time: each of a plan's
// sweeps goes through Supervisor::start_sweep (the same state machine and interlocks as
// sweep.start) and is waited for; an operator step waits for queue.continue. Every change is
// saved (queue_store.hpp) and announced as a "queue.changed" notification. After a restart the
// queue is loaded and stays stopped until queue.start. queue.stop ends the queue after the
// current plan, or with now = true aborts that plan's sweep. A plan that does not complete
// stops the queue, so nothing runs on a rig left in doubt.
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/plan_kinds.hpp"
#include "rheovane/daemon/queue_core.hpp"
#include "rheovane/daemon/queue_store.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/sweep_engine.hpp"

namespace rheovane::daemon {

// stopped: nothing starts; running: the next pending plan starts once the rig is idle;
// stopping: the current plan finishes, then the queue stops.
enum class QueueRunState { stopped, running, stopping };
std::string_view to_string(QueueRunState s);

class Calibrator;  // calibration.hpp

class QueueRunner {
 public:
  using Notify = std::function<void(const std::string& method, const json& params)>;
  struct Context {
    Supervisor& supervisor;
    SweepEngine& engine;
    RunStore& store;
    const DaemonConfig& config;
    Notify notify;
    Calibrator* calibrator = nullptr;  // runs calibration plans; nullptr: the rig has no table to calibrate
  };

  // Loads DIR/queue.json (throws QueueFileError when it cannot be read) and starts the thread.
  QueueRunner(Context ctx, QueueOptions options);
  ~QueueRunner();  // shutdown()
  QueueRunner(const QueueRunner&) = delete;
  QueueRunner& operator=(const QueueRunner&) = delete;

  // The names sweep.start takes, to refuse a misspelt one in a plan's params.
  void set_sweep_param_names(std::vector<std::string> names);

  // The RPC side; refusals are jsonrpc::RpcError.
  json add(const json& plan, std::optional<std::size_t> position, const std::string& by);
  json list(std::size_t history) const;
  json get(const std::string& id) const;
  json move(const std::string& id, std::size_t position, const std::string& by);
  json remove(const std::string& id, const std::string& by);
  json clear(const std::string& by);
  json start(const std::string& by);
  json stop(bool now, const std::string& by);
  json continue_step(const std::string& by);

  // Stops the thread without ending the current plan: the file keeps it as current, so the next
  // start marks it interrupted (call before the supervisor's shutdown aborts its sweep).
  void shutdown();

 private:
  enum class Outcome { complete, failed, aborted, stopped_by_shutdown };
  struct Ended {
    Outcome outcome;
    std::string message;
  };

  void main_loop();
  // Runs the current item (mutex_ not held); what it ended as.
  Ended execute(const QueueItem& item);
  Ended run_sweeps(const QueueItem& item, const ExpandedPlan& plan);
  Ended run_calibration(const QueueItem& item);
  std::optional<Ended> wait_rig_idle();  // an Ended when the plan must end instead (shutdown, stop now, a fault)
  const ShakerCalibrationSetup* calibration_setup() const;
  Ended wait_for_operator(const QueueItem& item);
  // Waits for the run to close and the rig to leave it; its state ("complete", ...) or nullopt at shutdown.
  std::optional<std::string> wait_for_run(const std::string& run_id);
  Ended finish_result(const QueueItem& item);
  bool rig_ready(std::string& why_not) const;
  // Under mutex_: saves the queue and announces the change.
  void changed_locked(const std::string& event, const std::string& id, const std::string& by);
  json summary_locked(std::size_t history) const;
  [[nodiscard]] std::vector<std::string> sweep_param_names() const;

  Context ctx_;
  std::filesystem::path file_;

  mutable std::mutex mutex_;  // guards everything below
  std::vector<std::string> sweep_param_names_;
  std::condition_variable wake_;
  PlanQueue queue_;
  QueueRunState state_ = QueueRunState::stopped;
  std::string state_reason_ = "not started since the daemon started: queue.start runs it";
  bool abort_requested_ = false;  // queue.stop now: the current plan's sweep is being aborted
  std::string abort_by_;
  bool continue_requested_ = false;
  std::string continued_by_;
  bool quit_ = false;
  std::thread thread_;
};

}  // namespace rheovane::daemon
