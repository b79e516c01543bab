#include "rheovane/daemon/interlocks.hpp"

#include <spdlog/fmt/fmt.h>

#include <algorithm>
#include <cmath>

namespace rheovane::daemon {
namespace {

InterlockCheck unjudged(InterlockId id, double threshold, std::string unit) {
  InterlockCheck c;
  c.id = id;
  c.threshold = threshold;
  c.unit = std::move(unit);
  return c;
}

// Judges value > threshold, with the sentence the run file and the notification will carry.
InterlockCheck above(InterlockId id, std::optional<double> value, double threshold, const std::string& unit,
                     const char* what) {
  InterlockCheck c = unjudged(id, threshold, unit);
  if (!value || !std::isfinite(*value)) return c;
  c.judged = true;
  c.value = value;
  c.tripped = *value > threshold;
  c.detail = fmt::format("{} {:.4g} {} {} limit {:.4g} {}", what, *value, unit, c.tripped ? ">" : "<=", threshold, unit);
  return c;
}

double relative_error(double got, double want) { return std::abs(got - want) / std::max(std::abs(want), 1e-12); }

InterlockCheck generator_check(const InterlockInputs& in, const InterlockLimits& l) {
  InterlockCheck c = unjudged(InterlockId::generator_setpoint, l.setpoint_tolerance, "relative");
  if (!in.shaker || !in.setpoint.settled) return c;
  c.judged = true;
  const hal::ShakerReadback& r = *in.shaker;
  const Setpoint& s = in.setpoint;
  if (r.output_on != s.shaker_on) {
    c.tripped = true;
    c.value = 1.0;
    c.detail = fmt::format("generator output reads {} while the setpoint is {}", r.output_on ? "ON" : "off",
                           s.shaker_on ? "ON" : "off");
    return c;
  }
  if (!s.shaker_on) {
    c.value = 0.0;
    c.detail = "generator output off as commanded";
    return c;
  }
  const double ef = relative_error(r.frequency_hz, s.frequency_hz);
  const double ea = relative_error(r.amplitude_m, s.amplitude_m);
  c.value = std::max(ef, ea);
  c.tripped = *c.value > l.setpoint_tolerance;
  c.detail = fmt::format("generator reads {:.6g} Hz, {:.5g} mm against the setpoint {:.6g} Hz, {:.5g} mm "
                         "(deviation {:.3g} {} tolerance {:.3g})",
                         r.frequency_hz, r.amplitude_m * 1e3, s.frequency_hz, s.amplitude_m * 1e3, *c.value,
                         c.tripped ? ">" : "<=", l.setpoint_tolerance);
  return c;
}

// The later of a stamp and the moment the run went live: nothing before it counts against a stream.
std::optional<double> since_run(std::optional<double> stamp, std::optional<double> active_since) {
  if (!stamp) return active_since;
  if (!active_since) return stamp;
  return std::max(*stamp, *active_since);
}

// Sample time the stream's reader has found nothing new, valid or not: measured by the reader's
// own drain mark, so that a reader lagging behind the clock (a loaded host, a model faster than
// real time) does not make its sensor look silent.
std::optional<double> silence_s(const acq::LiveMonitor& m, std::size_t stream, std::optional<double> active_since) {
  const acq::StreamMonitor& s = m.streams[stream];
  const std::optional<double> from = since_run(s.newest_sample_s, active_since);
  if (!s.drained_to_s || !from) return std::nullopt;
  return std::max(0.0, *s.drained_to_s - *from);
}

// Sample time a stream has delivered only invalid samples (out of range, error codes).
std::optional<double> invalid_run_s(const acq::LiveMonitor& m, std::size_t stream, std::optional<double> active_since) {
  const acq::StreamMonitor& s = m.streams[stream];
  const std::optional<double> from = since_run(s.newest_valid_s, active_since);
  if (!s.newest_sample_s || !from) return std::nullopt;
  return std::max(0.0, *s.newest_sample_s - *from);
}

InterlockCheck silent_check(InterlockId id, const InterlockInputs& in, const InterlockLimits& l, std::size_t stream,
                            const char* what) {
  if (!in.point_active || !in.live) return unjudged(id, l.sensor_silent_s, "s");
  // Silent, or talking only nonsense: either way the stream cannot be judged by anything else.
  const std::optional<double> silence = silence_s(*in.live, stream, in.active_since_s);
  const std::optional<double> invalid = invalid_run_s(*in.live, stream, in.active_since_s);
  std::optional<double> worst = silence;
  if (invalid) worst = std::max(worst.value_or(*invalid), *invalid);
  InterlockCheck c = above(id, worst, l.sensor_silent_s, "s", what);
  if (c.tripped) {
    c.detail = fmt::format("{} (no sample for {:.3g} s, only invalid samples for {:.3g} s, of sample time)", c.detail,
                           silence.value_or(0.0), invalid.value_or(0.0));
  }
  return c;
}

InterlockCheck answering_check(InterlockId id, double silent_s, const InterlockLimits& l, const char* who) {
  InterlockCheck c = above(id, silent_s, l.instrument_silent_s, "s", who);
  if (c.tripped) c.detail = fmt::format("{} has not answered a readback for {:.3g} s", who, silent_s);
  return c;
}

}  // namespace

std::string_view to_string(InterlockId id) {
  switch (id) {
    case InterlockId::plate_acceleration: return "plate_acceleration";
    case InterlockId::vane_overspeed: return "vane_overspeed";
    case InterlockId::motor_current: return "motor_current";
    case InterlockId::generator_setpoint: return "generator_setpoint";
    case InterlockId::theta_silent: return "encoder_silent";
    case InterlockId::dz_silent: return "laser_silent";
    case InterlockId::live_data_stalled: return "live_data_stalled";
    case InterlockId::shaker_not_answering: return "shaker_not_answering";
    case InterlockId::motor_not_answering: return "motor_not_answering";
  }
  return "unknown";
}

std::vector<InterlockCheck> evaluate_interlocks(const InterlockInputs& in, const InterlockLimits& l) {
  std::vector<InterlockCheck> out;
  out.reserve(interlock_count);
  const bool live = in.point_active && in.live.has_value();
  out.push_back(above(InterlockId::plate_acceleration, live ? in.live->plate_acceleration_m_s2 : std::nullopt,
                      l.max_acceleration_m_s2 * (1.0 + l.acceleration_margin), "m/s^2",
                      "plate acceleration (2 pi f)^2 A"));
  out.push_back(above(InterlockId::vane_overspeed, live ? in.live->omega_rad_s : std::nullopt, l.max_vane_speed_rad_s,
                      "rad/s", "vane speed"));
  out.push_back(above(InterlockId::motor_current, in.motor ? std::optional(in.motor->current_a) : std::nullopt,
                      l.max_motor_current_a, "A", "motor current"));
  out.push_back(generator_check(in, l));
  out.push_back(silent_check(InterlockId::theta_silent, in, l, 0, "encoder silence"));
  out.push_back(silent_check(InterlockId::dz_silent, in, l, 1, "laser silence"));
  InterlockCheck stalled = above(InterlockId::live_data_stalled, live ? std::optional(in.live_unchanged_s) : std::nullopt,
                                 l.live_stalled_s, "s", "time without new live data");
  out.push_back(stalled);
  out.push_back(answering_check(InterlockId::shaker_not_answering, in.shaker_silent_s, l, "the shaker's generator"));
  out.push_back(answering_check(InterlockId::motor_not_answering, in.motor_silent_s, l, "the motor supply"));
  return out;
}

std::optional<std::string> suspend_condition(const InterlockInputs& in, const InterlockLimits& l) {
  // An instrument that missed a readback is probably reconnecting: wait for it, short of the interlock.
  const double grace = std::min(0.2, 0.5 * l.instrument_silent_s);
  if (in.shaker_silent_s > grace) return fmt::format("the shaker's generator is not answering ({:.2g} s): reconnecting", in.shaker_silent_s);
  if (in.motor_silent_s > grace) return fmt::format("the motor supply is not answering ({:.2g} s): reconnecting", in.motor_silent_s);
  if (!in.point_active || !in.live) return std::nullopt;
  for (std::size_t s = 0; s < in.live->streams.size(); ++s) {
    const std::optional<double> invalid = invalid_run_s(*in.live, s, in.active_since_s);
    if (invalid && *invalid > l.suspend_invalid_s) {
      return fmt::format("the {} delivers only invalid samples ({:.2g} s): out of range", s == 0 ? "encoder" : "laser",
                         *invalid);
    }
  }
  return std::nullopt;
}

std::optional<RigEvent> SuspenderTimer::update(bool holds, double now_s) {
  if (holds) {
    clear_since_.reset();
    if (suspended_) return std::nullopt;
    suspended_ = true;
    return RigEvent::suspend;
  }
  if (!suspended_) return std::nullopt;
  if (!clear_since_) clear_since_ = now_s;
  if (now_s - *clear_since_ < clear_after_s_) return std::nullopt;
  suspended_ = false;
  clear_since_.reset();
  return RigEvent::suspend_cleared;
}

}  // namespace rheovane::daemon
