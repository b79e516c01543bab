#pragma once
// Deadlines and reconnect backoff shared by every transport and driver: each exchange with an
// instrument carries a deadline, and a lost link is retried with exponential backoff so a
// dead instrument costs one fast failure per attempt, not a hang.
#include <algorithm>
#include <chrono>

namespace rheovane::drivers {

using SteadyClock = std::chrono::steady_clock;
using Deadline = SteadyClock::time_point;
using Millis = std::chrono::milliseconds;

inline Deadline deadline_in(std::chrono::nanoseconds d) { return SteadyClock::now() + d; }
inline bool expired(Deadline d) { return SteadyClock::now() >= d; }
// Milliseconds left, clamped to [0, int max], for poll().
inline int poll_timeout_ms(Deadline d) {
  auto left = std::chrono::duration_cast<Millis>(d - SteadyClock::now()).count();
  return static_cast<int>(std::clamp<long long>(left, 0, 1 << 30));
}

// Exponential backoff between reconnect attempts: first retry at once, then initial, doubling
// to max. ready() says whether an attempt is due; failed()/succeeded() move the schedule.
class Backoff {
 public:
  explicit Backoff(Millis initial = Millis(50), Millis max = Millis(2000)) : initial_(initial), max_(max) {}
  [[nodiscard]] bool ready() const { return SteadyClock::now() >= next_; }
  void failed() {
    // The first failure retries at once (a dropped TCP link usually reconnects at once).
    delay_ = failures_ == 0 ? Millis(0) : delay_.count() == 0 ? initial_ : std::min(max_, delay_ * 2);
    next_ = SteadyClock::now() + delay_;
    ++failures_;
  }
  void succeeded() {
    delay_ = Millis(0);
    next_ = {};
    failures_ = 0;
  }
  [[nodiscard]] Millis current_delay() const { return delay_; }
  [[nodiscard]] int consecutive_failures() const { return failures_; }

 private:
  Millis initial_, max_;
  Millis delay_{0};
  Deadline next_{};
  int failures_ = 0;
};

}  // namespace rheovane::drivers
