#include "rheovane/daemon/live_api.hpp"

#include <stdexcept>

namespace rheovane::daemon {
namespace {

using jsonrpc::json;
using jsonrpc::RpcError;
namespace code = jsonrpc::code;

json param(const char* name, const char* type, const char* description) {
  return {{"name", name}, {"required", false}, {"description", description}, {"schema", {{"type", type}}}};
}

}  // namespace

void register_live_api(jsonrpc::Dispatcher& d, LiveHub& hub, SweepEngine& engine) {
  d.add(
      "live.subscribe",
      [&hub](const json& params, const jsonrpc::CallContext& call) {
        if (call.transport != "websocket") {
          throw RpcError(code::invalid_request,
                         "live.subscribe pushes notifications on the caller's WebSocket: call it over /ws, not " +
                             call.transport);
        }
        std::vector<std::string> streams;
        if (params.is_object() && params.contains("streams")) {
          const json& s = params.at("streams");
          if (!s.is_array()) throw RpcError(code::invalid_params, "invalid parameter 'streams': expected an array of names");
          for (const auto& x : s) {
            if (!x.is_string()) throw RpcError(code::invalid_params, "invalid parameter 'streams': names are strings");
            streams.push_back(x.get<std::string>());
          }
        }
        const json p = params.is_object() ? params : json::object();
        const double rate = jsonrpc::optional_number(p, "rate_hz", 10.0, 1e-3, 1000.0);
        try {
          json r = hub.subscribe(call.peer, streams, rate);
          r["methods"] = {"live.omega", "live.spectrum", "live.point", "live.sweep", "live.signals"};
          // Who the subscription runs as: a page shows an operator's controls only to an operator
          // (the daemon still checks every call; this only spares an observer buttons that fail).
          r["principal"] = call.principal;
          r["role"] = call.role;
          return r;
        } catch (const std::invalid_argument& e) {
          throw RpcError(code::invalid_params, std::string("invalid parameter: ") + e.what());
        }
      },
      {"Push live results on this WebSocket: live.omega (rolling omega with its error), live.spectrum (Delta Z "
       "spectrum per segment), live.point (each point with its regime), live.sweep (running f1/f2), live.signals "
       "(theta and Delta Z since the last frame, about 10 frames/s, each stream as at most 10 time bins per frame "
       "with their min and max: theta in rad, Delta Z in mm; not decimated by rate_hz); each carries seq "
       "(consecutive per subscription) and decimated (frames skipped before it). The reply names the streams, "
       "the caller's principal and role",
       json::array({param("streams", "array",
                          "any of omega, spectrum, point, sweep, signals (default: all but signals, which is asked for "
                          "by name)"),
                    param("rate_hz", "number", "most omega/spectrum frames per second (default 10, at most 1000)")}),
       {{"name", "subscription"}, {"schema", {{"type", "object"}}}}});

  d.add(
      "live.unsubscribe",
      [&hub](const json&, const jsonrpc::CallContext& call) { return json{{"unsubscribed", hub.unsubscribe(call.peer)}}; },
      {"Stop the live notifications on this WebSocket", json::array(),
       {{"name", "result"}, {"schema", {{"type", "object"}}}}});

  d.add(
      "live.status",
      [&hub, &engine](const json&, const jsonrpc::CallContext&) {
        json j = hub.status();
        j["acquisition"] = engine.acquisition().counters_json();
        return j;
      },
      {"Live subscriptions and the acquisition loop's counters (samples read, drops by stream and policy, backlog)",
       json::array(), {{"name", "status"}, {"schema", {{"type", "object"}}}}});
}

}  // namespace rheovane::daemon
