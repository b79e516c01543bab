#pragma once
// Internal: time-aware unwrapping shared by the batch and streaming omega estimators.
// Consecutive valid samples are joined by the step folded into [-P/2, P/2). Across a gap (a
// time step more than 4x the mean of the last 16 steps) the vane may have turned more than half
// a period unseen, so the step is chosen as the one closest to what the recent rate predicts.
#include <array>
#include <cmath>
#include <cstddef>

namespace rheovane::analysis::detail {

class Unwrapper {
 public:
  explicit Unwrapper(double period) : period_(period) {}

  // Returns the unwrapped angle for a valid sample (times non-decreasing).
  double next(double t, double raw) {
    if (!(period_ > 0.0)) return raw;
    double y = raw;
    if (count_ > 0) {
      const double P = period_;
      double d = raw - prev_raw_;
      d -= P * std::floor(d / P + 0.5);
      if (count_ >= 3) {
        const std::size_t steps = std::min(count_, kHistory) - 1;
        const auto& old = hist_[(head_ + kHistory - steps) % kHistory];
        const auto& prev = hist_[head_];
        const double span = prev.t - old.t;
        const double dt = t - prev.t;
        if (span > 0.0 && dt > 4.0 * span / static_cast<double>(steps)) {
          const double pred = (prev.y - old.y) / span * dt;
          d += P * std::floor((pred - d) / P + 0.5);
        }
      }
      y = hist_[head_].y + d;
    }
    prev_raw_ = raw;
    head_ = (head_ + 1) % kHistory;
    hist_[head_] = {t, y};
    ++count_;
    return y;
  }

 private:
  static constexpr std::size_t kHistory = 17;  // 16 steps
  struct Point {
    double t = 0.0, y = 0.0;
  };
  double period_;
  double prev_raw_ = 0.0;
  std::array<Point, kHistory> hist_{};
  std::size_t head_ = 0, count_ = 0;
};

}  // namespace rheovane::analysis::detail
