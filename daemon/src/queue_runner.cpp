#include "rheovane/daemon/queue_runner.hpp"

#include "rheovane/daemon/calibration.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::RpcError;
namespace code = jsonrpc::code;
using namespace std::chrono_literals;

constexpr auto run_poll = 20ms;    // how often a running sweep's end is looked for
constexpr auto idle_poll = 200ms;  // how often a waiting queue looks at the rig again

}  // namespace

std::string_view to_string(QueueRunState s) {
  switch (s) {
    case QueueRunState::stopped:
      return "stopped";
    case QueueRunState::running:
      return "running";
    case QueueRunState::stopping:
      return "stopping";
  }
  return "?";
}

QueueRunner::QueueRunner(Context ctx, QueueOptions options)
    : ctx_(std::move(ctx)), file_(queue_file_path(ctx_.store.directory())), queue_(load_queue(file_, options)) {
  const std::size_t pending = queue_.pending().size();
  if (pending > 0 || !queue_.history().empty()) {
    spdlog::info("queue: {} pending plans kept from {} (not started: queue.start runs them)", pending, file_.string());
  }
  // An item the daemon died in is saved as interrupted now; without a file there is nothing to
  // save, and the runs directory stays as it was until the queue is used.
  if (std::error_code ec; std::filesystem::exists(file_, ec)) save_queue(file_, queue_);
  thread_ = std::thread([this] { main_loop(); });
}

QueueRunner::~QueueRunner() { shutdown(); }

void QueueRunner::set_sweep_param_names(std::vector<std::string> names) {
  std::lock_guard lock(mutex_);
  sweep_param_names_ = std::move(names);
}

std::vector<std::string> QueueRunner::sweep_param_names() const {
  std::lock_guard lock(mutex_);
  return sweep_param_names_;
}

void QueueRunner::shutdown() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void QueueRunner::changed_locked(const std::string& event, const std::string& id, const std::string& by) {
  try {
    save_queue(file_, queue_);
  } catch (const QueueFileError& e) {
    spdlog::error("queue: {} (the change is kept in memory; the file is written again at the next change)", e.what());
  }
  if (!ctx_.notify) return;
  json n = {{"event", event},
            {"id", id},
            {"by", by},
            {"state", std::string(to_string(state_))},
            {"reason", state_reason_},
            {"pending", queue_.pending().size()}};
  const QueueItem* item = id.empty() ? nullptr : queue_.find(id);
  if (item) n["item_state"] = std::string(to_string(item->state));
  n["current"] = queue_.current() ? json(queue_.current()->id) : json();
  ctx_.notify("queue.changed", n);
}

json QueueRunner::summary_locked(std::size_t history) const {
  json pending = json::array(), done = json::array();
  std::size_t operator_steps = 0;
  for (const auto& i : queue_.pending()) {
    pending.push_back(item_json(i));
    if (i.kind == PlanKind::operator_step) ++operator_steps;
  }
  const auto& h = queue_.history();
  for (std::size_t k = h.size() > history ? h.size() - history : 0; k < h.size(); ++k) done.push_back(item_json(h[k]));
  const double total = queue_.pending_estimate_s() + (queue_.current() ? queue_.current()->estimate_s : 0.0);
  json j = {{"state", std::string(to_string(state_))},
            {"reason", state_reason_},
            {"pending", pending},
            {"current", queue_.current() ? item_json(*queue_.current()) : json()},
            {"history", done},
            {"history_total", h.size()},
            {"max_items", queue_.max_items()},
            {"estimate_s", total},
            {"estimate", duration_text(total)},
            {"operator_steps", operator_steps},
            {"file", file_.string()}};
  j["estimate_note"] = fmt::format("settle + dwell per point x repeats of the pending plans and the current one{}",
                                   operator_steps == 0   ? std::string()
                                   : operator_steps == 1 ? std::string("; the operator step is not counted (it takes as "
                                                                       "long as the person does)")
                                                         : fmt::format("; the {} operator steps are not counted (they take "
                                                                       "as long as the person does)",
                                                                       operator_steps));
  return j;
}

json QueueRunner::add(const json& plan, std::optional<std::size_t> position, const std::string& by) {
  const ExpandedPlan e = expand_plan(plan, ctx_.config, sweep_param_names(), calibration_setup());
  QueueItem item;
  item.kind = e.kind;
  item.plan = plan;
  item.added_by = by;
  item.added_at = utc_now_iso8601();
  item.estimate_s = e.estimate_s;
  item.steps = e.sweeps.size();
  item.message = e.instruction;
  std::lock_guard lock(mutex_);
  const std::string id = queue_.add(std::move(item), position).id;
  changed_locked("added", id, by);
  return {{"id", id},
          {"position", position.value_or(queue_.pending().size() - 1)},
          {"estimate_s", e.estimate_s},
          {"estimate", duration_text(e.estimate_s)},
          {"sweeps", e.sweeps.size()},
          {"queue_estimate", duration_text(queue_.pending_estimate_s())},
          {"state", std::string(to_string(state_))}};
}

json QueueRunner::list(std::size_t history) const {
  std::lock_guard lock(mutex_);
  return summary_locked(history);
}

json QueueRunner::get(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const QueueItem* item = queue_.find(id);
  if (!item) throw RpcError(code::not_found, fmt::format("no queue item '{}': queue.list shows the ids", id));
  return item_json(*item);
}

json QueueRunner::move(const std::string& id, std::size_t position, const std::string& by) {
  std::lock_guard lock(mutex_);
  queue_.move(id, position);
  changed_locked("moved", id, by);
  return {{"id", id}, {"position", position}};
}

json QueueRunner::remove(const std::string& id, const std::string& by) {
  std::lock_guard lock(mutex_);
  const QueueItem item = queue_.remove(id);
  changed_locked("removed", id, by);
  return {{"removed", item_json(item)}};
}

json QueueRunner::clear(const std::string& by) {
  std::lock_guard lock(mutex_);
  const std::size_t n = queue_.clear();
  changed_locked("cleared", "", by);
  return {{"removed", n}};
}

json QueueRunner::start(const std::string& by) {
  if (ctx_.supervisor.state() == RigState::faulted) {
    throw RpcError(rig_state_error,
                   "the rig is faulted: check it, clear the fault with rig.reset ('rheovane reset'), then "
                   "start the queue");
  }
  std::lock_guard lock(mutex_);
  if (state_ == QueueRunState::running) return {{"state", "running"}, {"note", "the queue was already running"}};
  if (queue_.pending().empty() && !queue_.current()) {
    throw RpcError(code::not_running, "the queue has no pending plan: add one with queue.add ('rheovane queue add ...')");
  }
  state_ = QueueRunState::running;
  state_reason_ = "started" + (by.empty() ? "" : " by " + by);
  changed_locked("started", "", by);
  wake_.notify_all();
  return {{"state", "running"}, {"pending", queue_.pending().size()}};
}

json QueueRunner::stop(bool now, const std::string& by) {
  std::lock_guard lock(mutex_);
  const QueueItem* current = queue_.current();
  if (state_ == QueueRunState::stopped && !(now && current)) {
    throw RpcError(code::not_running, "the queue is not running (queue.list says why); nothing to stop");
  }
  const std::string who = by.empty() ? "" : " by " + by;
  if (!current) {
    state_ = QueueRunState::stopped;
    state_reason_ = "stopped" + who;
  } else {
    state_ = QueueRunState::stopping;
    state_reason_ = (now ? "stopping now" : "stopping after " + current->id) + who;
    if (now) {
      abort_requested_ = true;
      abort_by_ = by;
    }
  }
  changed_locked("stopping", current ? current->id : "", by);
  wake_.notify_all();
  return {{"state", std::string(to_string(state_))}, {"now", now}, {"current", current ? json(current->id) : json()}};
}

json QueueRunner::continue_step(const std::string& by) {
  std::lock_guard lock(mutex_);
  const QueueItem* current = queue_.current();
  if (!current || current->state != ItemState::waiting) {
    throw RpcError(code::not_running, "no operator step is waiting for queue.continue (queue.list shows what runs)");
  }
  continue_requested_ = true;
  continued_by_ = by;
  wake_.notify_all();
  return {{"continued", current->id}};
}

bool QueueRunner::rig_ready(std::string& why_not) const {
  const RigState s = ctx_.supervisor.state();
  if (s == RigState::faulted) {
    why_not = "the rig is faulted: check it, rig.reset ('rheovane reset'), then queue.start";
    return false;
  }
  why_not.clear();
  return s == RigState::idle && !ctx_.engine.running();
}

void QueueRunner::main_loop() {
  std::unique_lock lock(mutex_);
  while (!quit_) {
    if (state_ == QueueRunState::stopping && !queue_.current()) {
      state_ = QueueRunState::stopped;
      changed_locked("stopped", "", "");
    }
    if (state_ != QueueRunState::running) {
      wake_.wait_for(lock, idle_poll);
      continue;
    }
    if (queue_.pending().empty()) {
      state_ = QueueRunState::stopped;
      state_reason_ = "every plan has run: the queue is empty";
      changed_locked("stopped", "", "");
      continue;
    }
    std::string why;
    lock.unlock();
    const bool ready = rig_ready(why);
    lock.lock();
    if (!ready) {
      if (!why.empty()) {
        state_ = QueueRunState::stopped;
        state_reason_ = why;
        changed_locked("stopped", "", "");
      } else {
        wake_.wait_for(lock, idle_poll);  // a sweep started by hand: the queue waits for it
      }
      continue;
    }
    abort_requested_ = continue_requested_ = false;
    const QueueItem item = *queue_.begin_next(utc_now_iso8601());
    changed_locked("item_started", item.id, "");
    lock.unlock();
    const Ended ended = execute(item);
    lock.lock();
    if (ended.outcome == Outcome::stopped_by_shutdown) break;
    const ItemState end = ended.outcome == Outcome::complete  ? ItemState::complete
                          : ended.outcome == Outcome::aborted ? ItemState::aborted
                                                              : ItemState::failed;
    queue_.finish_current(end, ended.message, utc_now_iso8601());
    if (end != ItemState::complete) {
      state_ = QueueRunState::stopped;
      state_reason_ = fmt::format("{} ended {}: {}", item.id, to_string(end), ended.message);
    } else if (state_ == QueueRunState::stopping) {
      state_ = QueueRunState::stopped;
      state_reason_ = "stopped after " + item.id + " as asked";
    }
    changed_locked("item_finished", item.id, "");
  }
}

QueueRunner::Ended QueueRunner::execute(const QueueItem& item) {
  if (item.kind == PlanKind::operator_step) return wait_for_operator(item);
  if (item.kind == PlanKind::calibration) return run_calibration(item);
  ExpandedPlan plan;
  try {
    plan = expand_plan(item.plan, ctx_.config, sweep_param_names(), calibration_setup());  // the config may have changed since queue.add
  } catch (const std::exception& e) {
    return {Outcome::failed, std::string("the plan is no longer valid: ") + e.what()};
  }
  Ended ended = run_sweeps(item, plan);
  if (ended.outcome != Outcome::complete || item.kind == PlanKind::sweep) return ended;
  return finish_result(item);
}

QueueRunner::Ended QueueRunner::wait_for_operator(const QueueItem& item) {
  std::unique_lock lock(mutex_);
  wake_.wait(lock, [&] { return quit_ || continue_requested_ || abort_requested_; });
  if (quit_) return {Outcome::stopped_by_shutdown, ""};
  if (abort_requested_) return {Outcome::aborted, "the queue was stopped now" + (abort_by_.empty() ? "" : " by " + abort_by_)};
  return {Outcome::complete, item.message + ": continued" + (continued_by_.empty() ? "" : " by " + continued_by_)};
}

QueueRunner::Ended QueueRunner::run_sweeps(const QueueItem& item, const ExpandedPlan& plan) {
  for (std::size_t i = 0; i < plan.sweeps.size(); ++i) {
    std::string id;
    if (std::optional<Ended> stop = wait_rig_idle()) return *stop;
    try {
      id = ctx_.supervisor.start_sweep(plan.sweeps[i], {"queue " + item.id, "queue", item.added_by});
    } catch (const RigRefusal& e) {
      return {Outcome::failed, fmt::format("the rig refused sweep {} of {}: {}", i + 1, plan.sweeps.size(), e.what())};
    }
    {
      std::lock_guard lock(mutex_);
      queue_.current()->run_ids.push_back(id);
      changed_locked("run_started", item.id, "");
    }
    const auto state = wait_for_run(id);
    if (!state) return {Outcome::stopped_by_shutdown, ""};
    if (*state != "complete") {
      const auto run = ctx_.engine.current_run(id);
      const std::string why = run ? run->value("message", "") : "";
      return {*state == "aborted" ? Outcome::aborted : Outcome::failed,
              fmt::format("run {} ({} of {}) ended {}{}", id, i + 1, plan.sweeps.size(), *state, why.empty() ? "" : ": " + why)};
    }
  }
  return {Outcome::complete, fmt::format("{} run{} complete", plan.sweeps.size(), plan.sweeps.size() == 1 ? "" : "s")};
}

// Between the sweeps of one plan the previous run must have left the rig (idle again).
const ShakerCalibrationSetup* QueueRunner::calibration_setup() const {
  return ctx_.calibrator && ctx_.calibrator->setup() ? &*ctx_.calibrator->setup() : nullptr;
}

std::optional<QueueRunner::Ended> QueueRunner::wait_rig_idle() {
  std::unique_lock lock(mutex_);
  while (!quit_ && !abort_requested_ && !(ctx_.supervisor.state() == RigState::idle && !ctx_.engine.running())) {
    if (ctx_.supervisor.state() == RigState::faulted) return Ended{Outcome::failed, "the rig faulted between its sweeps"};
    wake_.wait_for(lock, run_poll);
  }
  if (quit_) return Ended{Outcome::stopped_by_shutdown, ""};
  if (abort_requested_) return Ended{Outcome::aborted, "the queue was stopped now" + (abort_by_.empty() ? "" : " by " + abort_by_)};
  return std::nullopt;
}

// A calibration plan: calibration.start's run, then the table its waiter writes from that run.
QueueRunner::Ended QueueRunner::run_calibration(const QueueItem& item) {
  if (!ctx_.calibrator) return {Outcome::failed, "this rig has no shaker table to calibrate"};
  if (std::optional<Ended> stop = wait_rig_idle()) return *stop;
  std::string id;
  try {
    id = ctx_.calibrator->start(item.plan.value("params", json::object()), ctx_.config, {"queue " + item.id, "queue", item.added_by})
             .at("run_id")
             .get<std::string>();
  } catch (const std::exception& e) {
    return {Outcome::failed, std::string("the calibration was refused: ") + e.what()};
  }
  {
    std::lock_guard lock(mutex_);
    queue_.current()->run_ids.push_back(id);
    changed_locked("run_started", item.id, "");
  }
  const auto state = wait_for_run(id);
  if (!state) return {Outcome::stopped_by_shutdown, ""};
  if (*state != "complete") return {*state == "aborted" ? Outcome::aborted : Outcome::failed, "calibration run " + id + " ended " + *state};
  json status = ctx_.calibrator->status();
  for (int i = 0; i < 600 && status.value("state", "") == "running"; ++i) {  // its waiter writes the file just after
    std::this_thread::sleep_for(run_poll);
    status = ctx_.calibrator->status();
  }
  if (status.value("state", "") != "complete") return {Outcome::failed, "no table written: " + status.value("message", std::string("?"))};
  std::lock_guard lock(mutex_);
  queue_.current()->result = status;
  queue_.current()->result_file = status.value("file", "");
  return {Outcome::complete, fmt::format("table of {} frequencies written to {}; rheovaned uses it from its next start",
                                         status.value("points", json::array()).size(), status.value("file", ""))};
}

std::optional<std::string> QueueRunner::wait_for_run(const std::string& run_id) {
  bool abort_sent = false;
  std::unique_lock lock(mutex_);
  for (;;) {
    if (quit_) return std::nullopt;
    if (abort_requested_ && !abort_sent) {
      const std::string by = abort_by_;
      lock.unlock();
      try {
        ctx_.supervisor.abort(by, "queue.stop now");
      } catch (const RigRefusal&) {
        // The run ended between the request and the abort: its own end is what counts.
      }
      lock.lock();
      abort_sent = true;
    }
    lock.unlock();
    const auto run = ctx_.engine.current_run(run_id);
    const std::string state = run ? run->value("state", "running") : "interrupted";
    const RigState rig = ctx_.supervisor.state();
    lock.lock();
    if (state != "running" && (rig == RigState::idle || rig == RigState::faulted)) return state;
    wake_.wait_for(lock, run_poll);
  }
}

QueueRunner::Ended QueueRunner::finish_result(const QueueItem& item) {
  std::vector<std::string> ids;
  {
    std::lock_guard lock(mutex_);
    ids = queue_.current()->run_ids;
  }
  try {
    std::vector<json> runs;
    for (const auto& id : ids) {
      auto run = ctx_.store.load(id);
      if (!run) throw std::runtime_error("run " + id + " is not in the runs directory");
      runs.push_back(std::move(*run));
    }
    const json result = item.kind == PlanKind::repeats ? repeats_result(runs) : amplitudes_result(runs);
    QueueItem with_runs = item;
    with_runs.run_ids = ids;
    const std::string file = write_plan_file(ctx_.store.directory(), with_runs, result);
    std::lock_guard lock(mutex_);
    queue_.current()->result = result;
    queue_.current()->result_file = file;
    return {Outcome::complete, fmt::format("{} runs complete; result in {}", ids.size(), file)};
  } catch (const std::exception& e) {
    return {Outcome::failed, fmt::format("its {} runs completed, but the result could not be made: {}", ids.size(), e.what())};
  }
}

}  // namespace rheovane::daemon
