#include "rheovane/daemon/limits.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

namespace rheovane::daemon {
namespace {

std::string range(double lo, double hi, const char* unit) {
  std::ostringstream os;
  os << "[" << lo << ", " << hi << "] " << unit;
  return os.str();
}

// Size (points x repeats) and duration ((settle + dwell) x points x repeats), from [limits].
// The adaptive plan's own bounds: what it looks for, its tolerance, its budgets.
template <typename Add>
void check_adaptive(const SweepPlan& p, const AdaptiveSpec& a, const RigLimits& l, Add&& add) {
  std::ostringstream os;
  if (a.targets.empty()) add("adaptive", "the adaptive plan has no targets: give some of " + transition_target_names());
  double lo = 0.0, hi = 0.0;
  if (!p.frequencies_hz.empty()) {
    lo = *std::min_element(p.frequencies_hz.begin(), p.frequencies_hz.end());
    hi = *std::max_element(p.frequencies_hz.begin(), p.frequencies_hz.end());
  }
  for (const auto& t : a.targets) {
    if (!(t.tolerance_hz >= 0.05 && t.tolerance_hz <= std::max(0.05, hi - lo))) {
      os.str("");
      os << "tolerance " << t.tolerance_hz << " Hz for " << to_string(t.target) << " must be in [0.05, " << hi - lo
         << "] Hz (the coarse pass spans " << lo << " to " << hi << " Hz)";
      add("adaptive", os.str());
    }
  }
  if (p.frequencies_hz.size() < 3) add("adaptive", "the coarse pass needs at least 3 frequencies to bracket a transition");
  if (a.max_points < static_cast<int>(p.frequencies_hz.size()) || a.max_points > static_cast<int>(l.max_points)) {
    os.str("");
    os << "max_points " << a.max_points << " must be in [" << p.frequencies_hz.size() << " (the coarse pass), "
       << l.max_points << " ([limits] max_points)]";
    add("adaptive", os.str());
  }
  if (!(a.max_minutes >= 0.0 && a.max_minutes <= l.max_run_hours * 60.0)) {
    os.str("");
    os << "max_minutes " << a.max_minutes << " must be in (0, " << l.max_run_hours * 60.0
       << "] ([limits] max_run_hours); leave it out for no rig-time budget";
    add("adaptive", os.str());
  }
  if (p.repeats != 1) {
    add("repeats", "an adaptive plan repeats points itself where the error bars demand it: leave 'repeats' out");
  }
}

template <typename Add>
void check_plan_size(const SweepPlan& p, const RigLimits& l, Add&& add) {
  if (p.adaptive) {
    // Bounded by its budgets: at most max_points points, and max_minutes of rig time when given.
    const double points = p.adaptive->max_points;
    const double hours = p.adaptive->max_minutes > 0.0
                             ? p.adaptive->max_minutes / 60.0
                             : points * (std::max(p.settle_s, 0.0) + std::max(p.dwell_s, 0.0)) / 3600.0;
    if (hours > l.max_run_hours) {
      std::ostringstream os;
      os << "the adaptive plan may take " << hours << " h (" << points << " points at most), above [limits] max_run_hours = "
         << l.max_run_hours << " h: lower max_points or give max_minutes";
      add("adaptive", os.str());
    }
    return;
  }
  const double points = static_cast<double>(p.frequencies_hz.size()) * std::max(p.repeats, 1);
  if (points > static_cast<double>(l.max_points)) {
    std::ostringstream os;
    os << "the plan has " << points << " points (" << p.frequencies_hz.size() << " frequencies x " << p.repeats
       << " repeats), above [limits] max_points = " << l.max_points << ": use fewer frequencies or repeats";
    add(p.repeats > 1 ? "repeats" : "frequencies_hz", os.str());
  }
  const double hours = points * (std::max(p.settle_s, 0.0) + std::max(p.dwell_s, 0.0)) / 3600.0;
  if (hours > l.max_run_hours) {
    std::ostringstream os;
    os << "the plan would take at least " << hours << " h ((settle " << p.settle_s << " s + dwell " << p.dwell_s
       << " s) x " << points << " points), above [limits] max_run_hours = " << l.max_run_hours
       << " h: shorten the dwell or use fewer points";
    add("dwell_s", os.str());
  }
}

}  // namespace

std::vector<LimitViolation> check_plan(const SweepPlan& p, const RigLimits& l) {
  std::vector<LimitViolation> v;
  auto add = [&](const std::string& param, const std::string& msg) { v.push_back({param, msg}); };
  std::ostringstream os;

  const double a_mm = p.amplitude_m * 1e3;
  if (!(p.amplitude_m >= l.min_amplitude_m && p.amplitude_m <= l.max_amplitude_m)) {
    os.str("");
    os << "amplitude " << a_mm << " mm is outside the shaker's range " << range(l.min_amplitude_m * 1e3, l.max_amplitude_m * 1e3, "mm");
    add("amplitude_mm", os.str());
  }
  if (p.frequencies_hz.empty()) add("frequencies_hz", "the sweep has no frequencies: give start:stop:step or a list");
  check_plan_size(p, l, add);
  if (p.adaptive) check_adaptive(p, *p.adaptive, l, add);
  for (double f : p.frequencies_hz) {
    if (!(f > 0.0)) {
      os.str("");
      os << "frequency " << f << " Hz must be > 0 (allowed " << range(l.min_frequency_hz, l.max_frequency_hz, "Hz") << ")";
      add("frequencies_hz", os.str());
      break;
    }
    if (l.calibrated_max_hz > 0.0 && (f < l.calibrated_min_hz || f > l.calibrated_max_hz)) {
      os.str("");
      os << "frequency " << f << " Hz is outside the shaker calibration, which covers "
         << range(l.calibrated_min_hz, l.calibrated_max_hz, "Hz") << " (" << l.calibration_origin
         << "): sweep inside it, or calibrate wider (rheovane calibrate)";
      add("frequencies_hz", os.str());
      break;
    }
    if (f < l.min_frequency_hz || f > l.max_frequency_hz) {
      os.str("");
      os << "frequency " << f << " Hz is outside the shaker's band " << range(l.min_frequency_hz, l.max_frequency_hz, "Hz");
      add("frequencies_hz", os.str());
      break;
    }
    const double accel = p.amplitude_m * std::pow(2.0 * std::numbers::pi * f, 2.0);
    if (accel > l.max_acceleration_m_s2) {
      os.str("");
      os << "at " << f << " Hz and " << a_mm << " mm the plate acceleration would be " << accel
         << " m/s^2, above the shaker limit " << l.max_acceleration_m_s2 << " m/s^2: lower the amplitude or the top frequency";
      add("frequencies_hz", os.str());
      break;
    }
  }
  if (!(p.dwell_s > 0.0 && p.dwell_s <= l.max_dwell_s)) {
    os.str("");
    os << "dwell " << p.dwell_s << " s must be in (0, " << l.max_dwell_s << "] s";
    add("dwell_s", os.str());
  }
  if (!(p.settle_s >= 0.0 && p.settle_s <= l.max_settle_s)) {
    os.str("");
    os << "settle " << p.settle_s << " s must be in [0, " << l.max_settle_s << "] s";
    add("settle_s", os.str());
  }
  if (p.repeats < 1 || p.repeats > l.max_repeats) {
    add("repeats", "repeats " + std::to_string(p.repeats) + " must be in [1, " + std::to_string(l.max_repeats) + "]");
  }
  if (!(p.motor_voltage_v >= 0.0 && p.motor_voltage_v <= l.max_motor_voltage_v)) {
    os.str("");
    os << "motor voltage " << p.motor_voltage_v << " V is outside " << range(0.0, l.max_motor_voltage_v, "V");
    add("motor_voltage_v", os.str());
  }
  if (!(p.motor_current_limit_a > 0.0 && p.motor_current_limit_a <= l.max_motor_current_a)) {
    os.str("");
    os << "motor current limit " << p.motor_current_limit_a << " A is outside (0, " << l.max_motor_current_a << "] A";
    add("motor_current_limit_a", os.str());
  }
  if (!(p.recovery_fraction > 0.0 && p.recovery_fraction < 1.0)) {
    add("recovery_fraction", "recovery_fraction must be in (0, 1) (0.5 for the experiment, 0.25 for the seed's simulations)");
  }
  if (p.psd_nperseg < 16 || p.psd_nperseg > (1u << 20)) {
    add("psd_nperseg", "psd_nperseg must be in [16, 1048576]");
  }
  return v;
}

}  // namespace rheovane::daemon
