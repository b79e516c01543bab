#pragma once
// The plan queue's data, without threads or sockets: the pending items in the order they will
// run, the one running (or waiting for a person), and the history of finished ones, each with
// its plan, who added it, its state, times and run ids. Edits (add at a position, move, remove,
// clear) and the state transitions are checked here; the runner (queue_runner.hpp) drives it and
// persists it (queue_store.hpp) after every change. Refusals are jsonrpc::RpcError with the code
// the API answers with and a message that says what to do.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rheovane::daemon {

using json = nlohmann::json;

// What a plan does (docs/QUEUE.md): one sweep; a step that waits for a person (queue.continue);
// the same sweep N times with the average curve and its spread; one sweep per amplitude with the
// fits of f1(A) and omega_max(A).
enum class PlanKind { sweep, operator_step, repeats, amplitudes, calibration };
// pending: waits its turn; running: its sweeps run; waiting: an operator step waits for
// queue.continue; complete, failed, aborted: how it ended; interrupted: the daemon stopped or
// died while it ran (its run is recovered by run_recovery).
enum class ItemState { pending, running, waiting, complete, failed, aborted, interrupted };

std::string_view to_string(PlanKind k);  // "sweep", "operator", "repeats", "amplitudes", "calibration"
std::string_view to_string(ItemState s);
std::optional<PlanKind> parse_plan_kind(std::string_view name);
std::optional<ItemState> parse_item_state(std::string_view name);
[[nodiscard]] bool is_finished(ItemState s);

struct QueueItem {
  std::string id;  // q-N, never reused
  PlanKind kind = PlanKind::sweep;
  json plan;  // as given to queue.add (validated there)
  ItemState state = ItemState::pending;
  std::string added_by;                        // the token's name (or the peer when no token identified the call)
  std::string added_at, started_at, ended_at;  // ISO 8601, UTC
  double estimate_s = 0.0;                     // rig time it will take (settle + dwell per point); 0 for an operator step
  std::size_t steps = 0;                       // sweeps it runs
  std::vector<std::string> run_ids;
  std::string message;  // why it ended as it did, or what the operator step asks
  json result;          // repeats and amplitudes: the plan's result (null until there is one)
  std::string result_file;
};

json item_json(const QueueItem& item);
// Throws std::runtime_error naming `where`, the field and what it held.
QueueItem item_from_json(const json& j, const std::string& where);

class PlanQueue {
 public:
  explicit PlanQueue(std::size_t max_items = 1000, std::size_t max_history = 1000);

  // Appends (or inserts at `position` among the pending items, 0 = next); gives the item its id.
  const QueueItem& add(QueueItem item, std::optional<std::size_t> position);
  // A pending item to `position` among the pending items (0 = next).
  void move(const std::string& id, std::size_t position);
  // Removes a pending item and returns it; the running one and finished ones are refused.
  QueueItem remove(const std::string& id);
  std::size_t clear();  // every pending item; returns how many

  // The first pending item becomes the current one (running); nullptr when none is pending.
  QueueItem* begin_next(const std::string& now);
  QueueItem* current() { return current_ ? &*current_ : nullptr; }
  [[nodiscard]] const QueueItem* current() const { return current_ ? &*current_ : nullptr; }
  // The current item ends in `state` (a finished one) and goes to the history.
  void finish_current(ItemState state, const std::string& message, const std::string& now);

  [[nodiscard]] const QueueItem* find(const std::string& id) const;
  [[nodiscard]] const std::vector<QueueItem>& pending() const { return pending_; }
  [[nodiscard]] const std::vector<QueueItem>& history() const { return history_; }  // oldest first
  [[nodiscard]] std::size_t max_items() const { return max_items_; }
  [[nodiscard]] double pending_estimate_s() const;

  // The file's form (queue_store.hpp) and back. Loading marks an item that was current (the
  // daemon stopped or died during it) interrupted and moves it to the history.
  [[nodiscard]] json to_json() const;
  static PlanQueue from_json(const json& j, const std::string& where, std::size_t max_items, std::size_t max_history);

 private:
  std::size_t pending_index(const std::string& id, const char* action) const;
  void trim_history();

  std::size_t max_items_, max_history_;
  std::size_t next_id_ = 1;
  std::vector<QueueItem> pending_;
  std::optional<QueueItem> current_;
  std::vector<QueueItem> history_;
};

}  // namespace rheovane::daemon
