#pragma once
// Faults the surrogate rig's virtual instruments can be told to have, for the supervisor's
// interlocks, suspenders and retries to be tested against: a generator whose real output drifts
// from its setpoint, a motor supply whose current climbs, a laser that falls silent or reads out
// of range for a while, a shaker that stops answering, and lost replies. Each is switched on from
// the scene file ([faults], times on the rig clock) or at run time (set_surrogate_faults).
#include <limits>
#include <optional>

#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::sim {

struct SurrogateFaults {
  static constexpr double never = std::numeric_limits<double>::infinity();
  // The generator's real output frequency runs away from its setpoint from this time on, at this
  // rate; its readback reports what it really does.
  double generator_drift_from_s = never;
  double generator_drift_hz_per_s = 0.0;
  // The supply's measured current climbs from this time on while its output is on (a jammed vane).
  double current_climb_from_s = never;
  double current_climb_a_per_s = 0.0;
  // The laser delivers nothing from this time on.
  double laser_silent_from_s = never;
  // The laser reads out of range (flagged samples) in [from, until).
  double laser_out_of_range_from_s = never;
  double laser_out_of_range_until_s = never;
  // The shaker's generator answers nothing (timeouts) in [from, until).
  double shaker_unresponsive_from_s = never;
  double shaker_unresponsive_until_s = never;
  // The next this many shaker commands (set_sine) get no reply (timeout), as a lost reply does.
  int shaker_lost_replies = 0;
};

// Reads [faults] (generator_drift_from_s, generator_drift_hz_per_s, current_climb_from_s,
// current_climb_a_per_s, laser_silent_from_s, laser_out_of_range_from_s / _until_s,
// shaker_unresponsive_from_s / _until_s, shaker_lost_replies).
SurrogateFaults surrogate_faults_from(const Scene& scene);

// The faults of a surrogate rig now, or nullopt when `rig` is not a surrogate rig.
std::optional<SurrogateFaults> surrogate_faults(hal::Rig& rig);
// Replaces them (thread-safe); false when `rig` is not a surrogate rig.
bool set_surrogate_faults(hal::Rig& rig, const SurrogateFaults& faults);

}  // namespace rheovane::sim
