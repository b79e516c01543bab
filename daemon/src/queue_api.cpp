#include "rheovane/daemon/queue_api.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::json;
using jsonrpc::RpcError;

json param(const char* name, const char* type, const char* description, bool required = false) {
  return {{"name", name}, {"required", required}, {"description", description}, {"schema", {{"type", type}}}};
}

json result_doc(const char* name) { return {{"name", name}, {"schema", {{"type", "object"}}}}; }

// The token's name (the audit trail's principal); the peer when no token identified the call.
std::string caller(const jsonrpc::CallContext& call) { return call.principal.empty() ? call.peer : call.principal; }

std::vector<std::string> sweep_param_names(const jsonrpc::Dispatcher& d) {
  std::vector<std::string> names;
  for (const auto& m : d.openrpc_document().value("methods", json::array())) {
    if (m.value("name", "") != "sweep.start") continue;
    for (const auto& p : m.value("params", json::array())) names.push_back(p.value("name", ""));
  }
  return names;
}

std::size_t position_param(const json& params, const char* name, bool required) {
  const long long max = 1'000'000;
  return static_cast<std::size_t>(required ? jsonrpc::require_integer(params, name, 0, max)
                                           : jsonrpc::optional_integer(params, name, 0, 0, max));
}

void register_edits(jsonrpc::Dispatcher& d, QueueRunner& q) {
  d.add("queue.add",
        [&q](const json& params, const jsonrpc::CallContext& call) {
          if (!params.is_object() || !params.contains("plan")) {
            throw RpcError(
                jsonrpc::code::invalid_params,
                "missing required parameter 'plan', e.g. {\"plan\":{\"kind\":\"sweep\",\"params\":{\"amplitude_mm\":0.026,"
                "\"start_hz\":30,\"stop_hz\":700,\"step_hz\":20}}} (docs/QUEUE.md lists the kinds)");
          }
          std::optional<std::size_t> position;
          if (params.contains("position")) position = position_param(params, "position", true);
          return q.add(params.at("plan"), position, caller(call));
        },
        {"Add a plan to the queue (checked now, as sweep.start would); returns its id and the rig time it will take",
         json::array({param("plan", "object",
                            "{kind: sweep | operator | repeats | amplitudes, ...}: sweep {params}, operator {message}, repeats "
                            "{params, count}, amplitudes {params, amplitudes_mm} (docs/QUEUE.md)",
                            true),
                      param("position", "integer", "where among the pending plans, 0 = next (default: the end)")}),
         result_doc("added")});
  d.add("queue.move",
        [&q](const json& params, const jsonrpc::CallContext& call) {
          return q.move(jsonrpc::require_string(params, "id"), position_param(params, "position", true), caller(call));
        },
        {"Move a pending plan to another place among the pending ones (0 = next)",
         json::array(
             {param("id", "string", "queue item id (q-N)", true), param("position", "integer", "new place, 0 = next", true)}),
         result_doc("moved")});
  d.add("queue.remove",
        [&q](const json& params, const jsonrpc::CallContext& call) {
          return q.remove(jsonrpc::require_string(params, "id"), caller(call));
        },
        {"Remove a pending plan (the running one is ended with queue.stop now)",
         json::array({param("id", "string", "queue item id (q-N)", true)}), result_doc("removed")});
  d.add("queue.clear", [&q](const json&, const jsonrpc::CallContext& call) { return q.clear(caller(call)); },
        {"Remove every pending plan (the running one and the history stay)", json::array(), result_doc("cleared")});
}

void register_control(jsonrpc::Dispatcher& d, QueueRunner& q) {
  d.add("queue.start", [&q](const json&, const jsonrpc::CallContext& call) { return q.start(caller(call)); },
        {"Start working through the pending plans, one at a time, once the rig is idle", json::array(), result_doc("state")});
  d.add("queue.stop",
        [&q](const json& params, const jsonrpc::CallContext& call) {
          return q.stop(params.is_object() && jsonrpc::optional_bool(params, "now", false), caller(call));
        },
        {"Stop the queue after the current plan, or with now=true at once (its sweep is aborted, the rig made safe)",
         json::array({param("now", "boolean", "abort the current plan instead of letting it finish (default false)")}),
         result_doc("state")});
  d.add("queue.continue", [&q](const json&, const jsonrpc::CallContext& call) { return q.continue_step(caller(call)); },
        {"Go on after an operator step (\"load glass beads, then continue\") once it is done", json::array(),
         result_doc("continued")});
  d.add("queue.list",
        [&q](const json& params, const jsonrpc::CallContext&) {
          return q.list(static_cast<std::size_t>(jsonrpc::optional_integer(params, "history", 20, 0, 1'000'000)));
        },
        {"The queue: its state and why, the pending plans in order, the current one, the newest finished ones, and the rig "
         "time it will take",
         json::array({param("history", "integer", "how many finished items to include, newest last (default 20)")}),
         result_doc("queue")});
  d.add("queue.get",
        [&q](const json& params, const jsonrpc::CallContext&) { return q.get(jsonrpc::require_string(params, "id")); },
        {"One queue item: its plan, state, times, who added it, its run ids and result",
         json::array({param("id", "string", "queue item id (q-N)", true)}), result_doc("item")});
}

}  // namespace

void register_queue_api(jsonrpc::Dispatcher& dispatcher, QueueRunner& runner) {
  runner.set_sweep_param_names(sweep_param_names(dispatcher));
  register_edits(dispatcher, runner);
  register_control(dispatcher, runner);
}

}  // namespace rheovane::daemon
