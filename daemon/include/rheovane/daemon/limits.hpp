#pragma once
// Interlocks: the envelope a sweep plan must stay inside before anything is sent to the rig.
// Defaults follow the rig's explored ranges (seed: 30-700 Hz, 0.014-0.053 mm) with margin, the
// shaker's acceleration limit, and the motor supply's OVP (docs/reference: protocols.md §4-5).
#include <string>
#include <vector>

#include "rheovane/daemon/run.hpp"

namespace rheovane::daemon {

struct RigLimits {
  double min_frequency_hz = 5.0;
  double max_frequency_hz = 1000.0;
  double min_amplitude_m = 1e-6;
  double max_amplitude_m = 0.1e-3;
  double max_acceleration_m_s2 = 1200.0;  // A (2 pi f)^2 at the plate
  double max_motor_voltage_v = 3.5;       // just under the supply's OVP
  double max_motor_current_a = 1.0;
  double max_dwell_s = 3600.0;
  double max_settle_s = 600.0;
  int max_repeats = 100;
  // A plan's size (frequencies x repeats) and its shortest duration ((settle + dwell) x that), so
  // a typo cannot book the rig for weeks ([limits] max_points, max_run_hours).
  std::size_t max_points = 2000;
  double max_run_hours = 24.0;
  // The band the shaker's mm-per-Vpp table covers (set at start from the table the driver uses;
  // both 0: no table, as on the in-process emulation). Outside it no Vpp is known for an amplitude.
  double calibrated_min_hz = 0.0, calibrated_max_hz = 0.0;
  std::string calibration_origin;  // the file or config the table came from, for the message
};

// One entry per violated limit: the parameter name, and a message naming the allowed range.
struct LimitViolation {
  std::string parameter;
  std::string message;
};

std::vector<LimitViolation> check_plan(const SweepPlan& plan, const RigLimits& limits);

}  // namespace rheovane::daemon
