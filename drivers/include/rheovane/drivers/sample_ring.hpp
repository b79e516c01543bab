#pragma once
// Bounded queue of timestamped samples between a driver's reader thread and the acquisition
// loop. When it overflows the oldest samples go and the loss is counted and reported by the
// next drain, never silent.
#include <algorithm>
#include <cstdint>
#include <deque>
#include <mutex>
#include <span>

#include "rheovane/hal/sample.hpp"

namespace rheovane::drivers {

class SampleRing {
 public:
  explicit SampleRing(std::size_t capacity) : capacity_(capacity) {}
  void push(const hal::Sample& s) {
    std::lock_guard lock(mutex_);
    if (q_.size() >= capacity_) {
      q_.pop_front();
      ++lost_;
    }
    q_.push_back(s);
  }
  // Moves up to out.size() samples; lost_since_last = samples dropped since the previous drain.
  std::size_t drain(std::span<hal::Sample> out, bool& more, std::uint64_t& lost_since_last) {
    std::lock_guard lock(mutex_);
    std::size_t n = 0;
    while (n < out.size() && !q_.empty()) {
      out[n++] = q_.front();
      q_.pop_front();
    }
    more = !q_.empty();
    lost_since_last = lost_ - reported_;
    reported_ = lost_;
    return n;
  }
  [[nodiscard]] std::uint64_t lost() const {
    std::lock_guard lock(mutex_);
    return lost_;
  }

 private:
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::deque<hal::Sample> q_;
  std::uint64_t lost_ = 0, reported_ = 0;
};

// Timestamps for values of a fixed-rate stream that arrive in chunks: each value is stamped
// one period after the previous one, pulled gently toward its receipt time (the last value of
// a chunk was sampled about when it arrived), and snapped to it after a gap. This gives
// smooth stamps on the receiver's clock without a timestamp on the wire.
class StreamStamper {
 public:
  explicit StreamStamper(double rate_hz, double snap_s = 0.01) : period_(1.0 / rate_hz), snap_(snap_s) {}
  // Stamp for value i of n received together at t_rx.
  double stamp(double t_rx, std::size_t i, std::size_t n) {
    double by_receipt = t_rx - static_cast<double>(n - 1 - i) * period_;
    double t;
    if (!started_) {
      t = by_receipt;
      started_ = true;
    } else {
      // A value can only arrive after it was sampled, so its receipt time bounds its stamp from
      // above. Late (a gap, lost values): snap forward. Ahead of the receipt bound (the anchor
      // came from a delayed chunk): pull back, but never closer than half a period to the last
      // stamp, so a burst cannot crowd values onto one instant.
      const double expected = last_ + period_;
      const double err = by_receipt - expected;
      if (err > snap_) {
        t = by_receipt;
      } else if (err < 0.0) {
        t = std::max(by_receipt, last_ + 0.5 * period_);
      } else {
        t = expected + 0.02 * err;
      }
    }
    last_ = t;
    return t;
  }
  void restart() { started_ = false; }

 private:
  double period_, snap_;
  double last_ = 0.0;
  bool started_ = false;
};

}  // namespace rheovane::drivers
