#include "rheovane/daemon/queue_core.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <stdexcept>
#include <utility>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::RpcError;
namespace code = jsonrpc::code;

constexpr std::array<std::pair<PlanKind, std::string_view>, 5> kind_names{{
    {PlanKind::sweep, "sweep"},
    {PlanKind::operator_step, "operator"},
    {PlanKind::repeats, "repeats"},
    {PlanKind::amplitudes, "amplitudes"},
    {PlanKind::calibration, "calibration"},
}};
constexpr std::array<std::pair<ItemState, std::string_view>, 7> state_names{{
    {ItemState::pending, "pending"},
    {ItemState::running, "running"},
    {ItemState::waiting, "waiting"},
    {ItemState::complete, "complete"},
    {ItemState::failed, "failed"},
    {ItemState::aborted, "aborted"},
    {ItemState::interrupted, "interrupted"},
}};

template <class E, std::size_t N>
std::optional<E> parse_name(const std::array<std::pair<E, std::string_view>, N>& names, std::string_view name) {
  for (const auto& [value, text] : names) {
    if (text == name) return value;
  }
  return std::nullopt;
}

template <class E, std::size_t N>
std::string_view name_of(const std::array<std::pair<E, std::string_view>, N>& names, E value) {
  for (const auto& [v, text] : names) {
    if (v == value) return text;
  }
  return "?";
}

std::string text_field(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key)) return {};
  if (!j.at(key).is_string()) throw std::runtime_error(fmt::format("{}: '{}' must be a string", where, key));
  return j.at(key).get<std::string>();
}

}  // namespace

std::string_view to_string(PlanKind k) { return name_of(kind_names, k); }
std::string_view to_string(ItemState s) { return name_of(state_names, s); }
std::optional<PlanKind> parse_plan_kind(std::string_view name) { return parse_name(kind_names, name); }
std::optional<ItemState> parse_item_state(std::string_view name) { return parse_name(state_names, name); }

bool is_finished(ItemState s) {
  return s == ItemState::complete || s == ItemState::failed || s == ItemState::aborted || s == ItemState::interrupted;
}

json item_json(const QueueItem& item) {
  json j = {{"id", item.id},
            {"kind", std::string(to_string(item.kind))},
            {"plan", item.plan},
            {"state", std::string(to_string(item.state))},
            {"added_by", item.added_by},
            {"added_at", item.added_at},
            {"started_at", item.started_at},
            {"ended_at", item.ended_at},
            {"estimate_s", item.estimate_s},
            {"steps", item.steps},
            {"run_ids", item.run_ids},
            {"message", item.message}};
  if (!item.result.is_null()) j["result"] = item.result;
  if (!item.result_file.empty()) j["result_file"] = item.result_file;
  return j;
}

QueueItem item_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw std::runtime_error(where + ": an item must be an object");
  QueueItem item;
  item.id = text_field(j, "id", where);
  if (item.id.empty()) throw std::runtime_error(where + ": an item has no 'id'");
  const std::string at = where + ", item " + item.id;
  const std::string kind = text_field(j, "kind", at), state = text_field(j, "state", at);
  const auto k = parse_plan_kind(kind);
  if (!k) throw std::runtime_error(fmt::format("{}: kind '{}' is not one of sweep, operator, repeats, amplitudes", at, kind));
  const auto s = parse_item_state(state);
  if (!s) {
    throw std::runtime_error(
        fmt::format("{}: state '{}' is not one of pending, running, waiting, complete, failed, aborted, interrupted", at, state));
  }
  item.kind = *k;
  item.state = *s;
  item.plan = j.value("plan", json::object());
  item.added_by = text_field(j, "added_by", at);
  item.added_at = text_field(j, "added_at", at);
  item.started_at = text_field(j, "started_at", at);
  item.ended_at = text_field(j, "ended_at", at);
  item.message = text_field(j, "message", at);
  item.result_file = text_field(j, "result_file", at);
  try {
    item.estimate_s = j.value("estimate_s", 0.0);
    item.steps = j.value("steps", std::size_t{0});
    item.run_ids = j.value("run_ids", std::vector<std::string>{});
  } catch (const json::exception& e) {
    throw std::runtime_error(fmt::format("{}: {}", at, e.what()));
  }
  item.result = j.value("result", json());
  return item;
}

PlanQueue::PlanQueue(std::size_t max_items, std::size_t max_history) : max_items_(max_items), max_history_(max_history) {}

const QueueItem& PlanQueue::add(QueueItem item, std::optional<std::size_t> position) {
  if (pending_.size() >= max_items_) {
    throw RpcError(code::busy, fmt::format("the queue is full: {} pending items ([queue] max_items = {}); remove some "
                                           "(queue.remove, queue.clear) or let them run first",
                                           pending_.size(), max_items_));
  }
  if (position && *position > pending_.size()) {
    throw RpcError(code::invalid_params, fmt::format("invalid parameter 'position': {} is past the end of the queue (0 to {}; "
                                                     "leave it out to append)",
                                                     *position, pending_.size()));
  }
  item.id = fmt::format("q-{}", next_id_++);
  item.state = ItemState::pending;
  const auto at = pending_.begin() + static_cast<std::ptrdiff_t>(position.value_or(pending_.size()));
  return *pending_.insert(at, std::move(item));
}

std::size_t PlanQueue::pending_index(const std::string& id, const char* action) const {
  const auto it = std::find_if(pending_.begin(), pending_.end(), [&](const QueueItem& i) { return i.id == id; });
  if (it != pending_.end()) return static_cast<std::size_t>(it - pending_.begin());
  if (current_ && current_->id == id) {
    throw RpcError(code::busy, fmt::format("item {} is {}: only a pending item can be {}; queue.stop {{\"now\": true}} "
                                           "ends the running one",
                                           id, to_string(current_->state), action));
  }
  if (find(id)) {
    throw RpcError(code::invalid_params,
                   fmt::format("item {} has finished (it is kept in the history): only a pending item can be {}", id, action));
  }
  throw RpcError(code::not_found, fmt::format("no queue item '{}': queue.list shows the ids", id));
}

void PlanQueue::move(const std::string& id, std::size_t position) {
  const std::size_t from = pending_index(id, "moved");
  if (position >= pending_.size()) {
    throw RpcError(code::invalid_params, fmt::format("invalid parameter 'position': {} is past the end of the queue (0 to {})",
                                                     position, pending_.size() - 1));
  }
  QueueItem item = std::move(pending_[from]);
  pending_.erase(pending_.begin() + static_cast<std::ptrdiff_t>(from));
  pending_.insert(pending_.begin() + static_cast<std::ptrdiff_t>(position), std::move(item));
}

QueueItem PlanQueue::remove(const std::string& id) {
  const std::size_t at = pending_index(id, "removed");
  QueueItem item = std::move(pending_[at]);
  pending_.erase(pending_.begin() + static_cast<std::ptrdiff_t>(at));
  return item;
}

std::size_t PlanQueue::clear() {
  const std::size_t n = pending_.size();
  pending_.clear();
  return n;
}

QueueItem* PlanQueue::begin_next(const std::string& now) {
  if (current_ || pending_.empty()) return nullptr;
  current_ = std::move(pending_.front());
  pending_.erase(pending_.begin());
  current_->state = current_->kind == PlanKind::operator_step ? ItemState::waiting : ItemState::running;
  current_->started_at = now;
  return &*current_;
}

void PlanQueue::finish_current(ItemState state, const std::string& message, const std::string& now) {
  if (!current_) throw std::logic_error("PlanQueue::finish_current without a current item");
  if (!is_finished(state)) throw std::logic_error("PlanQueue::finish_current with a state that is not an end");
  current_->state = state;
  current_->message = message;
  current_->ended_at = now;
  history_.push_back(std::move(*current_));
  current_.reset();
  trim_history();
}

void PlanQueue::trim_history() {
  if (history_.size() <= max_history_) return;
  history_.erase(history_.begin(), history_.begin() + static_cast<std::ptrdiff_t>(history_.size() - max_history_));
}

const QueueItem* PlanQueue::find(const std::string& id) const {
  if (current_ && current_->id == id) return &*current_;
  for (const auto* list : {&pending_, &history_}) {
    for (const auto& i : *list) {
      if (i.id == id) return &i;
    }
  }
  return nullptr;
}

double PlanQueue::pending_estimate_s() const {
  double s = 0.0;
  for (const auto& i : pending_) s += i.estimate_s;
  return s;
}

json PlanQueue::to_json() const {
  json pending = json::array(), history = json::array();
  for (const auto& i : pending_) pending.push_back(item_json(i));
  for (const auto& i : history_) history.push_back(item_json(i));
  json j = {{"format", "rheovane-queue"}, {"version", 1}, {"next_id", next_id_}, {"pending", pending}, {"history", history}};
  j["current"] = current_ ? item_json(*current_) : json();
  return j;
}

PlanQueue PlanQueue::from_json(const json& j, const std::string& where, std::size_t max_items, std::size_t max_history) {
  if (!j.is_object() || j.value("format", "") != "rheovane-queue") {
    throw std::runtime_error(where + ": not a rheovane queue file (no \"format\": \"rheovane-queue\")");
  }
  if (j.value("version", 0) != 1)
    throw std::runtime_error(where + ": queue file version " + j.value("version", json()).dump() + ", this daemon reads 1");
  PlanQueue q(max_items, max_history);
  try {
    q.next_id_ = j.at("next_id").get<std::size_t>();
  } catch (const json::exception&) {
    throw std::runtime_error(where + ": 'next_id' must be a positive integer");
  }
  auto list = [&](const char* key) {
    const json& a = j.value(key, json::array());
    if (!a.is_array()) throw std::runtime_error(fmt::format("{}: '{}' must be an array", where, key));
    return a;
  };
  for (const auto& i : list("pending")) q.pending_.push_back(item_from_json(i, where));
  for (const auto& i : list("history")) q.history_.push_back(item_from_json(i, where));
  if (j.contains("current") && !j.at("current").is_null()) {
    QueueItem was = item_from_json(j.at("current"), where);
    was.state = ItemState::interrupted;
    was.message = "the daemon stopped while it " + std::string(was.kind == PlanKind::operator_step ? "waited" : "ran") +
                  (was.run_ids.empty() ? "" : "; its last run is recovered as interrupted (rheovane runs)");
    q.history_.push_back(std::move(was));
    q.trim_history();
  }
  for (const auto& i : q.pending_) {
    if (i.state != ItemState::pending)
      throw std::runtime_error(fmt::format("{}: pending item {} has state {}", where, i.id, to_string(i.state)));
  }
  return q;
}

}  // namespace rheovane::daemon
