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
//
// Pacing is anchored, not absolute: simulation time t maps to wall time anchor_wall +
// (t - anchor_sim) / pace. When the model falls behind that mapping by more than
// max_catch_up_s (the clock sat idle between sweeps, or the model is slower than real time for a
// while), the anchor moves to (now, t): the time already lost is not caught up in a burst, so a
// paced scene runs in real time from the first sweep on. Smaller lags (scheduling jitter) are
// caught up, so a paced sweep keeps pace with the wall clock on average.
class SimulationClock final : public Clock {
 public:
  using Advance = std::function<void(double t_s)>;
  using WallClock = std::chrono::steady_clock;
  static constexpr double max_catch_up_s = 0.1;

  explicit SimulationClock(Advance advance, double pace = 0.0)
      : advance_(std::move(advance)), pace_(pace), anchor_wall_(WallClock::now()) {}

  [[nodiscard]] double now_s() const override {
    std::lock_guard lock(mutex_);
    return now_;
  }
  void wait_until(double t_s) override {
    double from = 0.0;
    {
      std::lock_guard lock(mutex_);
      if (t_s <= now_) return;
      from = now_;
    }
    if (pace_ > 0.0) reanchor_if_behind(from);
    advance_(t_s);
    {
      std::lock_guard lock(mutex_);
      now_ = t_s;
    }
    if (pace_ > 0.0) std::this_thread::sleep_until(due(t_s));
  }
  [[nodiscard]] bool is_simulated() const override { return true; }
  [[nodiscard]] double pace() const { return pace_; }

 private:
  // Wall time at which simulation time t_s is due under the current anchor.
  [[nodiscard]] WallClock::time_point due(double t_s) const {
    return anchor_wall_ +
           std::chrono::duration_cast<WallClock::duration>(std::chrono::duration<double>((t_s - anchor_sim_s_) / pace_));
  }
  // Called before each advance from `from_s` (only the thread that advances the clock does):
  // if from_s was due long ago, the model starts again from now instead of catching up.
  void reanchor_if_behind(double from_s) {
    const auto wall_now = WallClock::now();
    if (wall_now - due(from_s) > std::chrono::duration<double>(max_catch_up_s)) {
      anchor_wall_ = wall_now;
      anchor_sim_s_ = from_s;
    }
  }

  Advance advance_;
  double pace_;
  WallClock::time_point anchor_wall_;
  double anchor_sim_s_ = 0.0;
  mutable std::mutex mutex_;
  double now_ = 0.0;
};

}  // namespace rheovane::hal
