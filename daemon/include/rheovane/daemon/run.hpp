#pragma once
// What a sweep is asked to do (SweepPlan), what each point yields (PointResult), and the
// whole run (RunRecord) as the sweep engine, the store and the API see it.
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "rheovane/analysis/series.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

namespace rheovane::daemon {

using json = nlohmann::json;

// How a point ended. ok: measured; failed: an instrument or the analysis failed it (the run
// fails with it); aborted: the sweep was aborted during it; faulted: an interlock tripped during
// it; discarded: interrupted (pause, a suspender) and redone when the sweep went on.
enum class PointStatus { ok, failed, aborted, faulted, discarded };
// Where a run is: running until the sweep ends, then how it ended. interrupted: the daemon died
// during the run; its file was recovered at the next start (run_recovery.hpp).
enum class RunState { running, complete, aborted, failed, faulted, interrupted };

// The names clients, run files and journals use (the wire and file format): to_string and back.
// parse_* gives nullopt for a name it does not know.
std::string_view to_string(PointStatus s);
std::string_view to_string(RunState s);
std::optional<PointStatus> parse_point_status(std::string_view name);
std::optional<RunState> parse_run_state(std::string_view name);
// For what is read back from a file: the value, or std::runtime_error naming `where` (the file,
// the point), the name read and the names known.
PointStatus require_point_status(std::string_view name, std::string_view where);
RunState require_run_state(std::string_view name, std::string_view where);
// JSON: the name; reading an unknown name throws json::other_error with the name and the known ones.
void to_json(json& j, PointStatus s);
void from_json(const json& j, PointStatus& s);
void to_json(json& j, RunState s);
void from_json(const json& j, RunState& s);

// What an adaptive sweep is asked to find: a transition of analysis::Transitions.
enum class TransitionTarget { f1, f_max, f2 };
std::string_view to_string(TransitionTarget t);
std::optional<TransitionTarget> parse_transition_target(std::string_view name);
std::string transition_target_names();  // "f1, f_max, f2": for messages

// An adaptive sweep (daemon/adaptive_sweep.hpp): the plan's frequencies are the coarse pass;
// then points go where they most reduce the targets' errors, until each is within its tolerance
// or a budget (points, rig minutes) is spent.
struct AdaptiveTargetSpec {
  TransitionTarget target = TransitionTarget::f1;
  double tolerance_hz = 2.0;
};
struct AdaptiveSpec {
  std::vector<AdaptiveTargetSpec> targets;
  int max_points = 60;       // the coarse pass included
  double max_minutes = 0.0;  // rig time (settle + dwell per point); 0: no budget but [limits]
};

struct SweepPlan {
  std::string material = "steel";
  double amplitude_m = 0.026e-3;
  std::vector<double> frequencies_hz;
  double dwell_s = 2.0;
  double settle_s = 1.0;
  int repeats = 1;
  double motor_voltage_v = 3.0;
  double motor_current_limit_a = 0.5;
  double recovery_fraction = 0.5;  // f2 at this fraction of omega_max (0.5 experiment, 0.25 sims)
  std::size_t psd_nperseg = 1024;
  std::optional<AdaptiveSpec> adaptive;  // absent: a uniform sweep over frequencies_hz x repeats
};

// The scalars of one point: what status, tables and the run's NXdata need.
struct PointSummary {
  int index = 0;
  int repeat = 0;
  double frequency_hz = 0.0;
  PointStatus status = PointStatus::ok;
  std::string message;
  int retries = 0;  // instrument commands retried for this point (what and why in message)
  std::string reason;  // why the sweep chose this point ("grid", "coarse pass", "bisect f1 bracket ...")
  double omega = 0.0;
  double omega_err = 0.0;
  bool omega_ok = false;
  bool stalled = true;
  std::string regime;  // frictional | fluidized | recovered (set once the sweep's transitions are known)
  double period_doubling_index = 0.0;
  double acq_start_s = 0.0;  // on the rig clock
  double settle_taken_s = 0.0;  // setpoint change to acquisition start
  double dwell_taken_s = 0.0;   // the acquisition window's length
  // Drive reference: phase and amplitude of the f line in Delta Z at acq_start_s (lock-in), so
  // theta and Delta Z can be aligned to the drive afterwards. NaN when it could not be measured.
  double drive_phase_rad = std::numeric_limits<double>::quiet_NaN();
  double drive_amplitude_m = 0.0;
  std::size_t theta_count = 0, dz_count = 0;
  std::size_t invalid_theta = 0, invalid_dz = 0;
  std::size_t lost_theta = 0, lost_dz = 0;  // reported lost by the drivers (frame gaps), not in the records
};

// A point with its records: held only until it is written to the run file.
struct PointResult {
  PointSummary summary;
  analysis::Series theta;       // rad
  analysis::Series dz;          // m
  analysis::Spectrum spectrum;  // mm^2/Hz
};

struct RunRecord {
  std::string id;
  RunState state = RunState::running;
  std::string message;
  json fault;                 // the interlock that tripped: {interlock, value, threshold, unit, detail}; null if none
  SweepPlan plan;
  std::string scene;
  std::string scene_text;  // the scene file's own text (emulated rigs), so the run says what ran
  std::string rig;
  std::string requested_by;   // peer address
  std::string requested_via;  // http | websocket | in-process
  std::string started_by;     // principal (token name) that started the run; "" when none
  std::string ended_by;       // principal that aborted it; "" when it ended by itself
  std::string start_time, end_time;  // ISO 8601, UTC
  std::vector<PointSummary> points;
  analysis::Transitions transitions;
  double f1_theory_hz = 0.0;
  json adaptive;     // an adaptive sweep's outcome: why it stopped, each target found or not and why; null otherwise
  std::string file;  // final HDF5 path
};

json plan_to_json(const SweepPlan& p);
SweepPlan plan_from_json(const json& j);
json point_summary_json(const PointSummary& p);
json transitions_json(const RunRecord& r);
json run_summary_json(const RunRecord& r, bool with_points);

// Every field, for the run journal (run_journal.hpp), and back: a point's summary, and what a run
// is before its first point (id, plan, where and by whom it was asked for, start time).
json point_record_json(const PointSummary& p);
PointSummary point_record_from_json(const json& j);
json run_header_json(const RunRecord& r);
RunRecord run_header_from_json(const json& j);
// f1, f_max, f2 from the points that have an omega, and each point's regime from them.
void settle_transitions(RunRecord& r);
// One point per frequency: the mean of its repeats, with error max(their standard error, their
// combined stated errors). The bootstrap of detect_transitions then varies every point by its
// error; given raw repeats it varies only the repeated frequencies, which understates the error
// of a curve whose repeats an adaptive sweep put at a few frequencies only.
std::vector<analysis::SweepPoint> merge_repeats(std::vector<analysis::SweepPoint> points);
// The transitions of a run's curve as its plan defines them: an adaptive plan's from the merged
// repeats (what its stop decision saw), a uniform plan's from the points as they are.
analysis::Transitions plan_transitions(const std::vector<analysis::SweepPoint>& curve, const SweepPlan& plan);

std::string utc_now_iso8601();

}  // namespace rheovane::daemon
