// A plan's checks at queue.add: its kind, its own keys, every sweep it will run (through
// parse_sweep_params, so the messages are sweep.start's), and the plan's size as a whole.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/plan_kinds.hpp"

#include "rheovane/daemon/calibration.hpp"
#include "rheovane/keys/closest.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::RpcError;
namespace code = jsonrpc::code;

struct KindKeys {
  PlanKind kind;
  std::vector<std::string> keys;
};

const std::vector<KindKeys>& kind_keys() {
  static const std::vector<KindKeys> k{
      {PlanKind::sweep, {"kind", "params"}},
      {PlanKind::operator_step, {"kind", "message"}},
      {PlanKind::repeats, {"kind", "params", "count"}},
      {PlanKind::amplitudes, {"kind", "params", "amplitudes_mm"}},
      {PlanKind::calibration, {"kind", "params"}},
  };
  return k;
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// A key nobody reads is refused with the one probably meant, as the dispatcher does for params.
void refuse_unknown(const json& object, const std::vector<std::string>& known, const std::string& where) {
  for (const auto& [key, value] : object.items()) {
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    const auto close = keys::closest(key, known);
    throw RpcError(code::invalid_params,
                   fmt::format("invalid parameter '{}.{}': unknown{}; {} takes {}", where, key,
                               close ? fmt::format(" (did you mean '{}'?)", *close) : std::string(), where, joined(known)));
  }
}

PlanKind require_kind(const json& plan) {
  if (!plan.is_object() || !plan.contains("kind") || !plan.at("kind").is_string()) {
    throw RpcError(code::invalid_params,
                   "invalid parameter 'plan': expected an object with \"kind\": sweep | operator | repeats | amplitudes | "
                   "calibration, e.g. "
                   "{\"kind\":\"sweep\",\"params\":{\"amplitude_mm\":0.026,\"start_hz\":30,\"stop_hz\":700,\"step_hz\":20}}");
  }
  const std::string name = plan.at("kind").get<std::string>();
  const auto kind = parse_plan_kind(name);
  if (!kind) {
    throw RpcError(code::invalid_params,
                   fmt::format("invalid parameter 'plan.kind': '{}' is not one of sweep, operator, repeats, amplitudes, "
                               "calibration",
                               name));
  }
  return *kind;
}

const json& require_params(const json& plan, const std::vector<std::string>& sweep_param_names) {
  if (!plan.contains("params") || !plan.at("params").is_object()) {
    throw RpcError(code::invalid_params,
                   "invalid parameter 'plan.params': expected sweep.start's parameters as an object, e.g. "
                   "{\"amplitude_mm\":0.026,\"start_hz\":30,\"stop_hz\":700,\"step_hz\":20}");
  }
  if (!sweep_param_names.empty()) refuse_unknown(plan.at("params"), sweep_param_names, "plan.params");
  return plan.at("params");
}

void add_sweep(ExpandedPlan& e, json params, const DaemonConfig& config) {
  SweepPlan p = parse_sweep_params(params, config);
  e.estimate_s += sweep_estimate_s(params, p);
  e.sweep_params.push_back(std::move(params));
  e.sweeps.push_back(std::move(p));
}

void expand_amplitudes(ExpandedPlan& e, const json& plan, const json& params, const DaemonConfig& config) {
  if (params.contains("amplitude_mm")) {
    throw RpcError(code::invalid_params,
                   "invalid parameter 'plan.params.amplitude_mm': an amplitudes plan takes its amplitudes "
                   "from 'plan.amplitudes_mm'; leave amplitude_mm out of params");
  }
  const json list = plan.value("amplitudes_mm", json());
  const auto max = static_cast<std::size_t>(config.limits.max_repeats);
  if (!list.is_array() || list.size() < 3 || list.size() > max) {
    throw RpcError(code::invalid_params, fmt::format("invalid parameter 'plan.amplitudes_mm': expected 3 to {} amplitudes in mm "
                                                     "(three at least, so the fits have an error), e.g. [0.02, 0.026, 0.035]",
                                                     max));
  }
  std::set<double> seen;
  for (const auto& a : list) {
    if (!a.is_number())
      throw RpcError(code::invalid_params, "invalid parameter 'plan.amplitudes_mm': every entry must be a number (mm)");
    if (!seen.insert(a.get<double>()).second) {
      throw RpcError(code::invalid_params,
                     fmt::format("invalid parameter 'plan.amplitudes_mm': {} mm is given twice", a.get<double>()));
    }
    json p = params;
    p["amplitude_mm"] = a;
    add_sweep(e, std::move(p), config);
  }
}

// A calibration plan: calibration.start's parameters, checked against the table that drives the
// shaker now (its band, the laser's Nyquist frequency) as calibration.start checks them.
void expand_calibration(ExpandedPlan& e, const json& plan, const DaemonConfig& config, const ShakerCalibrationSetup* setup) {
  if (!setup) {
    throw RpcError(code::invalid_params,
                   "invalid parameter 'plan.kind': this rig has no shaker table to calibrate (the in-process emulation "
                   "sets the plate's amplitude directly); on the lab rig name the table's file in [rig.shaker] "
                   "calibration_file, or run rheovaned on a wire scene");
  }
  const json params = plan.value("params", json::object());
  if (!params.is_object()) throw RpcError(code::invalid_params, "invalid parameter 'plan.params': expected calibration.start's parameters as an object");
  refuse_unknown(params, calibration_param_names(), "plan.params");
  CalibrationRequest request;
  SweepPlan p = calibration_plan(params, config, *setup, request);
  e.estimate_s += sweep_estimate_s(params, p);
  e.sweep_params.push_back(params);
  e.sweeps.push_back(std::move(p));
}

// The plan as a whole stays inside [limits] too: a repeats or amplitudes plan is many sweeps.
void check_size(const ExpandedPlan& e, const RigLimits& l) {
  std::size_t points = 0;
  for (const auto& s : e.sweeps) points += s.frequencies_hz.size() * static_cast<std::size_t>(s.repeats);
  if (points > l.max_points) {
    throw RpcError(code::invalid_params, fmt::format("invalid parameter 'plan': its sweeps hold {} points in all, above [limits] "
                                                     "max_points = {}; split it into several plans",
                                                     points, l.max_points));
  }
  if (e.estimate_s > l.max_run_hours * 3600.0) {
    throw RpcError(code::invalid_params, fmt::format("invalid parameter 'plan': it would take {} of rig time, above [limits] "
                                                     "max_run_hours = {}; split it into several plans",
                                                     duration_text(e.estimate_s), l.max_run_hours));
  }
}

}  // namespace

double sweep_estimate_s(const json& params, const SweepPlan& plan) {
  double points = static_cast<double>(plan.frequencies_hz.size()) * plan.repeats;
  const json adaptive = params.value("adaptive", json());
  if (adaptive.is_object() && adaptive.value("max_points", json()).is_number()) points = adaptive["max_points"].get<double>();
  return points * (std::max(plan.settle_s, 0.0) + std::max(plan.dwell_s, 0.0));
}

std::string duration_text(double seconds) {
  const long s = std::lround(std::max(seconds, 0.0));
  if (s >= 3600) return fmt::format("{} h {:02} min", s / 3600, (s % 3600) / 60);
  if (s >= 60) return fmt::format("{} min {:02} s", s / 60, s % 60);
  return fmt::format("{} s", s);
}

ExpandedPlan expand_plan(const json& plan, const DaemonConfig& config, const std::vector<std::string>& sweep_param_names,
                         const ShakerCalibrationSetup* calibration) {
  ExpandedPlan e;
  e.kind = require_kind(plan);
  const auto& keys =
      std::find_if(kind_keys().begin(), kind_keys().end(), [&](const KindKeys& k) { return k.kind == e.kind; })->keys;
  refuse_unknown(plan, keys, "plan");
  switch (e.kind) {
    case PlanKind::operator_step: {
      const json m = plan.value("message", json());
      if (!m.is_string() || m.get<std::string>().empty() || m.get<std::string>().size() > 2000) {
        throw RpcError(code::invalid_params,
                       "invalid parameter 'plan.message': expected what the person is to do, as text of "
                       "1 to 2000 characters, e.g. \"load glass beads, then continue\"");
      }
      e.instruction = m.get<std::string>();
      return e;
    }
    case PlanKind::sweep:
      add_sweep(e, require_params(plan, sweep_param_names), config);
      break;
    case PlanKind::repeats: {
      const json& params = require_params(plan, sweep_param_names);
      const auto count = jsonrpc::require_integer(plan, "count", 2, config.limits.max_repeats);
      for (long long i = 0; i < count; ++i) add_sweep(e, params, config);
      break;
    }
    case PlanKind::amplitudes:
      expand_amplitudes(e, plan, require_params(plan, sweep_param_names), config);
      break;
    case PlanKind::calibration:
      expand_calibration(e, plan, config, calibration);
      break;
  }
  check_size(e, config.limits);
  return e;
}

}  // namespace rheovane::daemon
