#pragma once
// Hosts an in-process hal::Rig (the virtual rig) for the virtual instruments: serialises
// every call into it (the SCPI server threads, the laser and encoder streamers all touch it),
// and runs a pump thread that advances the rig's clock with wall time and records its
// sensor samples, so the streaming instruments can look up theta(t) and Delta Z(t).
#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "rheovane/hal/rig.hpp"

namespace rheovane::sim::instruments {

struct TimedValue {
  double t_s = 0.0;
  double value = 0.0;
  bool valid = true;
};

class RigHost {
 public:
  // pump_period_s: how often the rig is advanced and sampled (wall time).
  explicit RigHost(std::unique_ptr<hal::Rig> rig, double pump_period_s = 0.002);
  ~RigHost();
  RigHost(const RigHost&) = delete;
  RigHost& operator=(const RigHost&) = delete;

  void start();
  void stop();

  // Runs f(rig) under the rig lock.
  template <class F>
  auto with_rig(F&& f) {
    std::lock_guard lock(rig_mutex_);
    return f(*rig_);
  }

  // Seconds since start() on the host's wall clock (the timebase of the lookups below).
  [[nodiscard]] double now_s() const;
  // How a lookup between two recorded samples reads: interpolated, or the nearest sample (for a
  // sensor sampling at the record's own rate, where interpolating between two samples would only
  // smooth the signal: |cos(pi f / rate)| of a tone at f, 0.1 at 800 Hz for 1500 Hz).
  enum class Pick { interpolate, nearest };
  // Sensor value at time t (from the recorded history; the newest value when t is ahead of it).
  // nullopt before the first sample.
  std::optional<TimedValue> angle_at(double t_s) const;
  std::optional<TimedValue> displacement_at(double t_s, Pick pick = Pick::interpolate) const;
  // How far behind now_s() a streaming sensor must read for the record to hold the instant it
  // reads: the pump fills it every pump period, late by a period or two under load. Reading
  // closer to now returns the newest sample held over, a staircase at the pump's rate.
  [[nodiscard]] double record_lag_s() const { return 4.0 * period_s_ + 0.002; }
  // The rate of the displacement record (the model's own laser or displacement rate).
  [[nodiscard]] double displacement_rate_hz() const;
  // True when the model has stopped delivering Delta Z: it was pumped `gap_s` past its newest
  // height (a laser that fell silent in the model's faults). A slow pump is not a silence.
  [[nodiscard]] bool displacement_silent(double gap_s) const;
  [[nodiscard]] std::string description() const;

 private:
  void pump();
  static std::optional<TimedValue> lookup(const std::deque<TimedValue>& h, double t_s, Pick pick = Pick::interpolate);

  std::unique_ptr<hal::Rig> rig_;
  double period_s_;
  double displacement_rate_hz_;  // read once: the pump holds the rig's lock for milliseconds
  mutable std::mutex rig_mutex_;
  mutable std::mutex history_mutex_;
  std::deque<TimedValue> angle_, displacement_;
  double pumped_to_s_ = 0.0;  // host time up to which the model has been advanced and read
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::chrono::steady_clock::time_point origin_;
};

}  // namespace rheovane::sim::instruments
