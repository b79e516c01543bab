#pragma once
// The queue's JSON-RPC methods (docs/QUEUE.md): queue.add, queue.list, queue.get, queue.move,
// queue.remove, queue.clear, queue.start, queue.stop, queue.continue. Roles and the audit trail
// come from the role table (auth_roles.cpp); changes are announced as "queue.changed".
#include "rheovane/daemon/queue_runner.hpp"
#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {

// Register after register_api: the plan check takes sweep.start's parameter names from it.
void register_queue_api(jsonrpc::Dispatcher& dispatcher, QueueRunner& runner);

}  // namespace rheovane::daemon
