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
  // Sensor value at time t (linear interpolation in the recorded history; the newest value
  // when t is ahead of it). nullopt before the first sample.
  std::optional<TimedValue> angle_at(double t_s) const;
  std::optional<TimedValue> displacement_at(double t_s) const;
  // True when the model has stopped delivering Delta Z: it was pumped `gap_s` past its newest
  // height (a laser that fell silent in the model's faults). A slow pump is not a silence.
  [[nodiscard]] bool displacement_silent(double gap_s) const;
  [[nodiscard]] std::string description() const;

 private:
  void pump();
  static std::optional<TimedValue> lookup(const std::deque<TimedValue>& h, double t_s);

  std::unique_ptr<hal::Rig> rig_;
  double period_s_;
  mutable std::mutex rig_mutex_;
  mutable std::mutex history_mutex_;
  std::deque<TimedValue> angle_, displacement_;
  double pumped_to_s_ = 0.0;  // host time up to which the model has been advanced and read
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::chrono::steady_clock::time_point origin_;
};

}  // namespace rheovane::sim::instruments
