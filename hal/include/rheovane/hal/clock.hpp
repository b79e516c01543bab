#pragma once
// Time sources. Hardware runs on the monotonic clock; emulation runs on the simulation's own
// clock, so a backend slower or faster than real time still yields correct rates and spectra.
#include <chrono>
#include <functional>
#include <mutex>
#include <thread>

namespace rheovane::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  // Seconds on this clock's timebase.
  [[nodiscard]] virtual double now_s() const = 0;
  // Blocks (or, for a simulation, advances the model) until now_s() >= t_s.
  virtual void wait_until(double t_s) = 0;
  [[nodiscard]] virtual bool is_simulated() const = 0;
};

class MonotonicClock final : public Clock {
 public:
  MonotonicClock() : origin_(std::chrono::steady_clock::now()) {}
  [[nodiscard]] double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - origin_).count();
  }
  void wait_until(double t_s) override {
    std::this_thread::sleep_until(origin_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>(t_s)));
  }
  [[nodiscard]] bool is_simulated() const override { return false; }

 private:
  std::chrono::steady_clock::time_point origin_;
};

// Simulation time, advanced by a model. wait_until() asks the model to integrate to t_s;
// with pace > 0 it also holds wall time to pace x real time (pace = 0: as fast as possible).
class SimulationClock final : public Clock {
 public:
  using Advance = std::function<void(double t_s)>;

  explicit SimulationClock(Advance advance, double pace = 0.0)
      : advance_(std::move(advance)), pace_(pace), wall_origin_(std::chrono::steady_clock::now()) {}

  [[nodiscard]] double now_s() const override {
    std::lock_guard lock(mutex_);
    return now_;
  }
  void wait_until(double t_s) override {
    {
      std::lock_guard lock(mutex_);
      if (t_s <= now_) return;
    }
    advance_(t_s);
    {
      std::lock_guard lock(mutex_);
      now_ = t_s;
    }
    if (pace_ > 0.0) {
      std::this_thread::sleep_until(wall_origin_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                       std::chrono::duration<double>(t_s / pace_)));
    }
  }
  [[nodiscard]] bool is_simulated() const override { return true; }

 private:
  Advance advance_;
  double pace_;
  std::chrono::steady_clock::time_point wall_origin_;
  mutable std::mutex mutex_;
  double now_ = 0.0;
};

}  // namespace rheovane::hal
