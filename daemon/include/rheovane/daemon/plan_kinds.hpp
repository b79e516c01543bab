#pragma once
// The plan kinds of the queue (docs/QUEUE.md): what a plan given to queue.add must hold, the
// sweeps it runs (each validated by parse_sweep_params, the same checks and messages as
// sweep.start), the rig time it will take, and the results of the repeats and amplitudes plans
// computed from their runs (plan_results.cpp).
#include <string>
#include <vector>

#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/queue_core.hpp"
#include "rheovane/daemon/run.hpp"

namespace rheovane::daemon {

struct ShakerCalibrationSetup;  // calibration.hpp

// A plan once checked: its kind, the sweep.start params of every sweep it runs in order (empty
// for an operator step) and their plans, the operator's instruction, the rig time it will take.
struct ExpandedPlan {
  PlanKind kind = PlanKind::sweep;
  std::vector<json> sweep_params;
  std::vector<SweepPlan> sweeps;
  std::string instruction;
  double estimate_s = 0.0;
};

// Checks `plan` ({"kind": ..., ...}) and expands it. `sweep_param_names`: the names sweep.start
// takes (from its method doc), to refuse a misspelt one inside "params"; empty: not checked.
// Throws jsonrpc::RpcError(invalid_params) naming the parameter and what is allowed.
// `calibration`: the shaker table a calibration plan measures against (nullptr: none on this rig).
ExpandedPlan expand_plan(const json& plan, const DaemonConfig& config, const std::vector<std::string>& sweep_param_names,
                         const ShakerCalibrationSetup* calibration = nullptr);

// The rig time of one sweep: points x (settle + dwell), the adaptive plan's point budget when
// it has one (params.adaptive.max_points), since it stops there at the latest.
double sweep_estimate_s(const json& params, const SweepPlan& plan);

// "2 h 05 min", "3 min 20 s", "40 s".
std::string duration_text(double seconds);

// Results from the runs of a plan (each as run.get gives it: points, plan). Repeats: the average
// curve omega(f) and omega/omega_max against f/f1 with their spread across the runs (the seed's
// Fig. 2). Amplitudes: f1 and omega_max per amplitude with errors, and the fits f1 = k sqrt(g/A)/2pi,
// f1 ~ A^p and omega_max = b A. Throw std::runtime_error when the runs cannot give one.
json repeats_result(const std::vector<json>& runs);
json amplitudes_result(const std::vector<json>& runs);

// The plan's result as a small NeXus file (DIR/plan-ID.nxs) that links to its runs' entries.
// Returns its path.
std::string write_plan_file(const std::filesystem::path& runs_dir, const QueueItem& item, const json& result);

}  // namespace rheovane::daemon
