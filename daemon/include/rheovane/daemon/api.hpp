#pragma once
// The daemon's JSON-RPC methods: rig.status, rig.reset, sweep.start, sweep.status, sweep.abort,
// sweep.pause, sweep.resume, run.list, run.get, calibration.start, calibration.status (with a calibrator;
// rpc.discover comes with the dispatcher). Each handler validates its parameters
// against the interlocks before anything reaches the rig.
#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {

class Calibrator;

struct ApiContext {
  SweepEngine& engine;
  RunStore& store;
  const DaemonConfig& config;
  Supervisor& supervisor;  // every request that changes the rig's state goes through it
  Calibrator* calibrator = nullptr;  // calibration.start / calibration.status (calibration.hpp)
};

void register_api(jsonrpc::Dispatcher& dispatcher, ApiContext ctx);

// sweep.start's params -> a plan; throws RpcError(invalid_params) naming the parameter and range.
SweepPlan parse_sweep_params(const jsonrpc::json& params, const DaemonConfig& config);

}  // namespace rheovane::daemon
