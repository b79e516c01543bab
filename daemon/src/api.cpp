#include "rheovane/daemon/api.hpp"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "rheovane/daemon/adaptive_sweep.hpp"
#include "rheovane/daemon/calibration.hpp"
#include "rheovane/keys/closest.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::json;
using jsonrpc::RpcError;
namespace code = jsonrpc::code;

// start, start +- step, ... towards stop (downwards when stop < start), stop included when it
// lies on the grid.
std::vector<double> expand_range(double start, double stop, double step) {
  std::vector<double> f;
  const double direction = stop < start ? -1.0 : 1.0;
  const double n = std::floor(std::fabs(stop - start) / step + 1e-9);
  for (int i = 0; i <= static_cast<int>(n); ++i) f.push_back(start + direction * step * i);
  return f;
}

// An adaptive plan's range without a step is its coarse pass: this many points over it. The
// coarse pass is the plan's fixed cost; 8 over the usual 0.6 f1 to 4 f1 still puts 4 or more
// on the fluidized plateau, and a pass in which nothing moved is followed by its midpoints
// (docs/performance/plans.md).
constexpr int adaptive_coarse_points = 8;

std::vector<double> parse_frequencies(const json& params, const RigLimits& l, bool adaptive) {
  if (params.contains("frequencies_hz")) {
    const json& list = params.at("frequencies_hz");
    if (!list.is_array() || list.empty()) {
      throw RpcError(code::invalid_params, "invalid parameter 'frequencies_hz': expected a non-empty array of numbers in Hz");
    }
    if (list.size() > l.max_points) {
      // Refused before anything is copied: the list alone may be the body's megabyte.
      throw RpcError(code::invalid_params, "invalid parameter 'frequencies_hz': " + std::to_string(list.size()) +
                                               " frequencies, above [limits] max_points = " + std::to_string(l.max_points));
    }
    std::vector<double> f;
    for (const auto& x : list) {
      if (!x.is_number()) throw RpcError(code::invalid_params, "invalid parameter 'frequencies_hz': every entry must be a number (Hz)");
      f.push_back(x.get<double>());
    }
    return f;
  }
  const double lo = -1e9, hi = 1e9;
  const double start = jsonrpc::require_number(params, "start_hz", lo, hi);
  const double stop = jsonrpc::require_number(params, "stop_hz", lo, hi);
  const double step = adaptive && !params.contains("step_hz") && stop != start
                          ? std::fabs(stop - start) / (adaptive_coarse_points - 1)
                          : jsonrpc::optional_number(params, "step_hz", 10.0, 1e-6, hi);
  if (!(start > 0.0)) {
    std::ostringstream os;
    os << "invalid parameter 'start_hz': frequency must be > 0 Hz (allowed [" << l.min_frequency_hz << ", "
       << l.max_frequency_hz << "] Hz)";
    throw RpcError(code::invalid_params, os.str());
  }
  if (!(stop > 0.0)) throw RpcError(code::invalid_params, "invalid parameter 'stop_hz': frequency must be > 0 Hz");
  if (std::fabs(stop - start) / step >= static_cast<double>(l.max_points)) {
    throw RpcError(code::invalid_params, "invalid parameter 'step_hz': the range would give more than " +
                                             std::to_string(l.max_points) + " points ([limits] max_points)");
  }
  return expand_range(start, stop, step);
}

// Says when stop_hz is not on the grid from start_hz (30:700:20 ends at 690 Hz), so nobody
// wonders where the last point went.
std::string range_note(const json& params, const SweepPlan& plan) {
  if (!params.contains("stop_hz") || plan.frequencies_hz.empty()) return {};
  const double stop = params.at("stop_hz").get<double>(), last = plan.frequencies_hz.back();
  if (std::fabs(stop - last) <= 1e-6 * std::max(1.0, std::fabs(stop))) return {};
  std::ostringstream os;
  os << "stop " << stop << " Hz is not on the " << params.value("step_hz", 10.0) << " Hz grid from " << plan.frequencies_hz.front()
     << " Hz: the last point is " << last << " Hz";
  return os.str();
}

json violations_json(const std::vector<LimitViolation>& v) {
  json a = json::array();
  for (const auto& x : v) a.push_back({{"parameter", x.parameter}, {"message", x.message}});
  return a;
}

json param(const char* name, const char* type, const char* description, bool required = false) {
  return {{"name", name}, {"required", required}, {"description", description}, {"schema", {{"type", type}}}};
}

// Who asked, for the run record (ended_by, as started_by: the token's name) and the rig.state
// reasons; the peer address only when no token identified the call ([auth] mode = "none").
std::string caller(const jsonrpc::CallContext& call) { return call.principal.empty() ? call.peer : call.principal; }

// Runs a supervisor request, answering its refusal as the JSON-RPC error it names.
template <class F>
json supervised(F&& body) {
  try {
    return body();
  } catch (const RigRefusal& e) {
    throw RpcError(e.code(), e.what());
  }
}

void register_supervision(jsonrpc::Dispatcher& d, const ApiContext& ctx) {
  d.add(
      "sweep.pause",
      [ctx](const json& params, const jsonrpc::CallContext& call) {
        const bool now = params.is_object() && params.value("now", false);
        return supervised([&] {
          ctx.supervisor.pause(now, caller(call));
          return json{{"state", std::string(to_string(ctx.supervisor.state()))}, {"now", now}};
        });
      },
      {"Pause the sweep at the end of the current point, or with now=true at once (shaker and motor off, the point "
       "discarded and redone on resume)",
       json::array({param("now", "boolean", "switch off at once instead of at the end of the point (default false)")}),
       {{"name", "result"}, {"schema", {{"type", "object"}}}}});
  d.add(
      "sweep.resume",
      [ctx](const json&, const jsonrpc::CallContext& call) {
        return supervised([&] {
          ctx.supervisor.resume(caller(call));
          return json{{"state", std::string(to_string(ctx.supervisor.state()))}};
        });
      },
      {"Resume a paused sweep with the next (or the interrupted) point", json::array(),
       {{"name", "result"}, {"schema", {{"type", "object"}}}}});
  d.add(
      "rig.reset",
      [ctx](const json&, const jsonrpc::CallContext& call) {
        return supervised([&] {
          ctx.supervisor.reset(caller(call));
          return json{{"state", std::string(to_string(ctx.supervisor.state()))}};
        });
      },
      {"Clear a latched fault (an interlock trip) once the rig has been checked; the next sweep may then start",
       json::array(), {{"name", "result"}, {"schema", {{"type", "object"}}}}});
}


// The adaptive object's keys, refused when unknown like the method's own parameters.
constexpr std::array<const char*, 4> adaptive_keys{"targets", "tolerance_hz", "max_points", "max_minutes"};

RpcError adaptive_error(const std::string& what) { return RpcError(code::invalid_params, "invalid parameter 'adaptive': " + what); }

void check_adaptive_keys(const json& a) {
  const std::vector<std::string> known(adaptive_keys.begin(), adaptive_keys.end());
  for (const auto& [key, value] : a.items()) {
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    const auto near = keys::closest(key, known);
    throw adaptive_error(fmt::format("unknown key '{}'{} (known: targets, tolerance_hz, max_points, max_minutes)", key.substr(0, 64),
                                     near ? " (did you mean '" + *near + "'?)" : std::string()));
  }
}

std::vector<TransitionTarget> parse_targets(const json& a) {
  const json list = a.value("targets", json::array({"f1", "f2"}));
  if (!list.is_array() || list.empty()) throw adaptive_error("'targets' must be a non-empty array of " + transition_target_names());
  std::vector<TransitionTarget> out;
  for (const auto& name : list) {
    const auto t = name.is_string() ? parse_transition_target(name.get<std::string>()) : std::nullopt;
    if (!t) throw adaptive_error("target " + name.dump() + " is not one of " + transition_target_names());
    if (std::find(out.begin(), out.end(), *t) != out.end()) throw adaptive_error("target " + name.dump() + " is given twice");
    out.push_back(*t);
  }
  return out;
}

// tolerance_hz: one number for every target, or {"f1": 2, "f2": 5}; default 2 Hz.
double tolerance_for(const json& a, TransitionTarget t) {
  const auto it = a.find("tolerance_hz");
  if (it == a.end()) return 2.0;
  const std::string name(to_string(t));
  if (it->is_object()) {
    for (const auto& [key, value] : it->items()) {
      if (!parse_transition_target(key)) throw adaptive_error("'tolerance_hz' names '" + key + "', not one of " + transition_target_names());
    }
    if (!it->contains(name)) throw adaptive_error("'tolerance_hz' gives no tolerance for target " + name);
    return jsonrpc::require_number(*it, name, -1e12, 1e12);
  }
  if (!it->is_number()) throw adaptive_error("'tolerance_hz' must be a number (Hz) or an object {\"f1\": 2, \"f2\": 5}");
  return it->get<double>();
}

AdaptiveSpec parse_adaptive(const json& a) {
  if (!a.is_object()) throw adaptive_error("expected an object, e.g. {\"targets\": [\"f1\", \"f2\"], \"tolerance_hz\": 2, \"max_points\": 60}");
  check_adaptive_keys(a);
  AdaptiveSpec spec;
  for (const TransitionTarget t : parse_targets(a)) spec.targets.push_back({t, tolerance_for(a, t)});
  // Range checks are check_plan's (limits.cpp); here only what the types must be.
  spec.max_points = static_cast<int>(jsonrpc::optional_integer(a, "max_points", 60, -1000000, 1000000));
  spec.max_minutes = jsonrpc::optional_number(a, "max_minutes", 0.0, -1e12, 1e12);
  return spec;
}

}  // namespace

SweepPlan parse_sweep_params(const json& params, const DaemonConfig& config) {
  if (!params.is_object()) {
    throw RpcError(code::invalid_params, "sweep.start takes named parameters (an object), e.g. "
                                         "{\"material\":\"steel\",\"amplitude_mm\":0.026,\"start_hz\":30,\"stop_hz\":700,\"step_hz\":20}");
  }
  const RigLimits& l = config.limits;
  SweepPlan p;
  p.material = jsonrpc::optional_string(params, "material", config.rig_material.value_or("steel"));
  if (p.material != "steel" && p.material != "glass" && p.material != "delrin") {
    throw RpcError(code::invalid_params, "invalid parameter 'material': '" + p.material + "' is not one of steel, glass, delrin");
  }
  if (config.rig_material && p.material != *config.rig_material) {
    throw RpcError(code::invalid_params, "invalid parameter 'material': the emulated rig holds " + *config.rig_material +
                                             " (" + config.rig_material_origin + "), so a sweep of " + p.material +
                                             " would be recorded wrongly: leave 'material' out, or start rheovaned on a " +
                                             p.material + " scene (e.g. scenes/surrogate-" + p.material + ".toml)");
  }
  p.amplitude_m = jsonrpc::require_number(params, "amplitude_mm", l.min_amplitude_m * 1e3, l.max_amplitude_m * 1e3) * 1e-3;
  if (params.contains("adaptive")) p.adaptive = parse_adaptive(params.at("adaptive"));
  p.frequencies_hz = parse_frequencies(params, l, p.adaptive.has_value());
  p.dwell_s = jsonrpc::optional_number(params, "dwell_s", config.sweep.dwell_s, -1e12, 1e12);
  p.settle_s = jsonrpc::optional_number(params, "settle_s", config.sweep.settle_s, -1e12, 1e12);
  p.repeats = static_cast<int>(jsonrpc::optional_integer(params, "repeats", 1, 1, l.max_repeats));
  p.motor_voltage_v = jsonrpc::optional_number(params, "motor_voltage_v", config.sweep.motor_voltage_v, -1e9, 1e9);
  p.motor_current_limit_a =
      jsonrpc::optional_number(params, "motor_current_limit_a", config.sweep.motor_current_limit_a, -1e9, 1e9);
  p.recovery_fraction = jsonrpc::optional_number(params, "recovery_fraction", 0.5, -1e9, 1e9);
  p.psd_nperseg = static_cast<std::size_t>(jsonrpc::optional_integer(
      params, "psd_nperseg", static_cast<long long>(config.sweep.psd_nperseg), 16, 1 << 20));
  const auto violations = check_plan(p, l);
  if (!violations.empty()) {
    throw RpcError(code::invalid_params, "invalid parameter '" + violations.front().parameter + "': " + violations.front().message,
                   {{"violations", violations_json(violations)}});
  }
  return p;
}

namespace {

void register_calibration(jsonrpc::Dispatcher& d, const ApiContext& ctx) {
  Calibrator* cal = ctx.calibrator;
  d.add(
      "calibration.start",
      [cal, ctx](const json& params, const jsonrpc::CallContext& call) {
        return cal->start(params, ctx.config, {call.peer, call.transport, call.principal});
      },
      {"Calibrate the shaker from the laser: a sweep with the vane off at a fixed commanded amplitude; the measured "
       "mm-per-Vpp table (with uncertainty and date) is written to the configured file, used from the next start",
       json::array({param("start_hz", "number", "first frequency, Hz (or give frequencies_hz)"),
                    param("stop_hz", "number", "last frequency, Hz"), param("step_hz", "number", "frequency step, Hz"),
                    param("frequencies_hz", "array", "explicit list of frequencies, Hz"),
                    param("amplitude_mm", "number", "commanded amplitude through the current table, mm (default 0.01)"),
                    param("dwell_s", "number", "acquisition per point, s (default 1)"),
                    param("settle_s", "number", "wait before acquiring, s (default 0.5)"),
                    param("repeats", "integer", "passes: the table's uncertainty is their standard error (default 3)")}),
       {{"name", "started"}, {"schema", {{"type", "object"}}}}});
  d.add(
      "calibration.status", [cal](const json&, const jsonrpc::CallContext&) { return cal->status(); },
      {"The last shaker calibration (running, complete with its table, or failed with why) and the configured file",
       json::array(), {{"name", "status"}, {"schema", {{"type", "object"}}}}});
}

}  // namespace

void register_api(jsonrpc::Dispatcher& d, ApiContext ctx) {
  if (ctx.calibrator) register_calibration(d, ctx);
  d.add(
      "rig.status", [ctx](const json&, const jsonrpc::CallContext&) { return ctx.supervisor.status(); },
      {"The rig's state and why, its interlocks, and the instruments' cached readbacks with their ages", json::array(),
       {{"name", "status"}, {"schema", {{"type", "object"}}}}});

  d.add(
      "sweep.start",
      [ctx](const json& params, const jsonrpc::CallContext& call) {
        const SweepPlan plan = parse_sweep_params(params, ctx.config);
        return supervised([&] {
          const std::string id = ctx.supervisor.start_sweep(plan, {call.peer, call.transport, call.principal});
          json r = {{"run_id", id},
                    {"points", planned_points(plan)},
                    {"material", plan.material},
                    {"material_from", params.contains("material") ? "as given"
                                      : ctx.config.rig_material ? "the emulated rig's, " + ctx.config.rig_material_origin
                                                                : std::string("the default: give 'material' for what the rig holds")},
                    {"first_hz", plan.frequencies_hz.front()},
                    {"last_hz", plan.frequencies_hz.back()}};
          if (const std::string note = range_note(params, plan); !note.empty()) r["note"] = note;
          if (plan.adaptive) {
            r["adaptive"] = {{"coarse_points", plan.frequencies_hz.size()}, {"max_points", plan.adaptive->max_points}};
          }
          return r;
        });
      },
      {"Start a frequency sweep at fixed amplitude; progress comes as sweep.progress notifications on /ws",
       json::array({param("amplitude_mm", "number", "shaker displacement amplitude A, mm", true),
                    param("material", "string", "steel | glass | delrin (default: the emulated rig's own, else steel; another than the emulated rig's is refused)"),
                    param("start_hz", "number", "first frequency, Hz (or give frequencies_hz)"),
                    param("stop_hz", "number", "last frequency, Hz (below start_hz: a downward sweep)"),
                    param("step_hz", "number", "frequency step, Hz (default 10)"),
                    param("frequencies_hz", "array", "explicit list of frequencies, Hz"),
                    param("dwell_s", "number", "acquisition time per point, s"),
                    param("settle_s", "number", "wait before acquiring, s"),
                    param("repeats", "integer", "passes over the frequency list"),
                    param("motor_voltage_v", "number", "vane motor voltage, V (default 3)"),
                    param("motor_current_limit_a", "number", "motor supply current limit, A"),
                    param("recovery_fraction", "number", "f2 at this fraction of omega_max (default 0.5)"),
                    param("psd_nperseg", "integer", "Welch segment length for the Delta Z spectra"),
                    param("adaptive", "object",
                          "find transitions with as few points as possible: {targets: [f1, f_max, f2], tolerance_hz: "
                          "2 or {f1: 2, f2: 5}, max_points: 60, max_minutes: rig-time budget}; the range (8 points "
                          "over it unless step_hz is given) or list is the coarse pass")}),
       {{"name", "started"}, {"schema", {{"type", "object"}}}}});

  d.add(
      "sweep.status",
      [ctx](const json&, const jsonrpc::CallContext&) {
        json j = ctx.engine.status();
        j["rig_state"] = std::string(to_string(ctx.supervisor.state()));
        return j;
      },
      {"State of the running (or last) sweep with its points so far", json::array(),
       {{"name", "status"}, {"schema", {{"type", "object"}}}}});

  d.add(
      "sweep.abort",
      [ctx](const json&, const jsonrpc::CallContext& call) {
        return supervised([&] {
          ctx.supervisor.abort(caller(call), "sweep.abort");
          return json{{"aborting", true}};
        });
      },
      {"Abort the running sweep: the shaker and the motor are switched off, the run file is closed as aborted",
       json::array(), {{"name", "result"}, {"schema", {{"type", "object"}}}}});

  d.add(
      "run.list",
      [ctx](const json&, const jsonrpc::CallContext&) {
        json runs = json::array();
        for (auto& r : ctx.store.list()) runs.push_back(std::move(r));
        return json{{"runs", runs}, {"directory", ctx.store.directory().string()}};
      },
      {"Finished runs in the runs directory, newest first", json::array(),
       {{"name", "runs"}, {"schema", {{"type", "object"}}}}});
  register_supervision(d, ctx);

  d.add(
      "run.get",
      [ctx](const json& params, const jsonrpc::CallContext&) {
        const std::string id = jsonrpc::require_string(params, "id");
        const auto live = ctx.engine.current_run(id);
        if (live && parse_run_state(live->value("state", "")) == RunState::running) return *live;
        if (auto stored = ctx.store.load(id)) return *stored;
        throw RpcError(code::not_found, "no run with id '" + id + "': call run.list for the known ids");
      },
      {"One run: metadata, points (f, omega, error, regime) and transitions",
       json::array({param("id", "string", "run id from sweep.start or run.list", true)}),
       {{"name", "run"}, {"schema", {{"type", "object"}}}}});
}

}  // namespace rheovane::daemon
