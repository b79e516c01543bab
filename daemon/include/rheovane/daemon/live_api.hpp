#pragma once
// The live JSON-RPC methods: live.subscribe {streams, rate_hz} and live.unsubscribe (WebSocket
// only: the notifications are pushed on the caller's session), live.status (subscriptions and
// the acquisition loop's counters: samples read, drops per stream and policy, backlog).
#include "rheovane/daemon/live_hub.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {

void register_live_api(jsonrpc::Dispatcher& dispatcher, LiveHub& hub, SweepEngine& engine);

}  // namespace rheovane::daemon
