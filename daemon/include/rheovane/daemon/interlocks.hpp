#pragma once
// Live interlocks and suspenders: pure judgements of what the supervisor thread sees (the
// acquisition loop's live monitor, the instruments' cached readbacks, the setpoint the sweep
// commanded). An interlock that trips latches a fault (shaker off, motor off, run ended); a
// suspender pauses the sweep while its condition holds and resumes it once the condition has
// cleared for a stated time. No threads and no I/O here, so the unit tests feed synthetic
// snapshots; the Supervisor (supervisor.hpp) gathers the inputs at >= 20 Hz and acts.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rheovane/daemon/acq_monitor.hpp"
#include "rheovane/daemon/rig_state.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::daemon {

// Thresholds. The acceleration and current limits are [limits]' own (the plan was checked
// against them); the rest come from [interlocks] in the config.
struct InterlockLimits {
  double max_acceleration_m_s2 = 1200.0;
  double acceleration_margin = 0.10;   // measured may exceed the plan's limit by this fraction (noise)
  double max_vane_speed_rad_s = 5.0;
  double max_motor_current_a = 1.0;
  double setpoint_tolerance = 0.02;    // relative, on frequency and amplitude
  double sensor_silent_s = 1.0;        // sample time a stream may be silent (its reader found nothing new) or deliver only invalid samples
  double live_stalled_s = 2.0;         // wall time with no new live data while a point runs
  double instrument_silent_s = 1.0;    // wall time an instrument may leave readbacks unanswered
  double suspend_invalid_s = 0.2;      // sample time of only invalid samples: suspend
  double suspend_clear_s = 1.0;        // a suspender's condition must have cleared this long (wall)
};

enum class InterlockId : std::uint8_t {
  plate_acceleration,
  vane_overspeed,
  motor_current,
  generator_setpoint,
  theta_silent,
  dz_silent,
  live_data_stalled,
  shaker_not_answering,
  motor_not_answering,
};
inline constexpr std::size_t interlock_count = 9;

std::string_view to_string(InterlockId id);

// The setpoint the sweep has commanded (what the readbacks must agree with).
struct Setpoint {
  bool shaker_on = false;
  double frequency_hz = 0.0;
  double amplitude_m = 0.0;
  bool motor_on = false;
  // False after a command failed: the instrument may or may not have applied it, so its
  // readback is not held against the setpoint until the next command succeeds.
  bool settled = true;
};

struct InterlockInputs {
  bool point_active = false;  // a run is live (running or suspended): the live-data checks apply
  std::optional<acq::LiveMonitor> live;
  // Rig-clock time the run went live: a stream is not held silent (or invalid) for longer than
  // the run has been asking it for data.
  std::optional<double> active_since_s;
  double live_unchanged_s = 0.0;  // wall time since the live snapshot last changed
  Setpoint setpoint;
  std::optional<hal::ShakerReadback> shaker;  // newest answered readback
  std::optional<hal::MotorReadback> motor;
  double shaker_silent_s = 0.0;  // wall time since the shaker last answered
  double motor_silent_s = 0.0;
};

// One interlock's verdict: its value now (when known) against its threshold.
struct InterlockCheck {
  InterlockId id = InterlockId::plate_acceleration;
  bool judged = false;   // false: no data to judge it on right now (e.g. no point running)
  bool tripped = false;
  std::optional<double> value;
  double threshold = 0.0;
  std::string unit;
  std::string detail;    // a sentence naming the value and the limit
};

// Every interlock, in InterlockId order.
std::vector<InterlockCheck> evaluate_interlocks(const InterlockInputs& in, const InterlockLimits& limits);

// A suspender's condition right now: why the sweep should wait, or nullopt when it may go on.
std::optional<std::string> suspend_condition(const InterlockInputs& in, const InterlockLimits& limits);

// Turns a condition sampled over time into suspend / suspend_cleared events: suspend as soon as
// it holds, cleared once it has been false for clear_after_s without a break.
class SuspenderTimer {
 public:
  explicit SuspenderTimer(double clear_after_s) : clear_after_s_(clear_after_s) {}
  std::optional<RigEvent> update(bool holds, double now_s);
  [[nodiscard]] bool suspended() const { return suspended_; }
  void reset() { suspended_ = false; clear_since_.reset(); }

 private:
  double clear_after_s_;
  bool suspended_ = false;
  std::optional<double> clear_since_;
};

}  // namespace rheovane::daemon
