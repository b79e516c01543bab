#pragma once
// When is the vane settled? A point's acquisition should start only once omega has stopped
// relaxing toward its new steady value. The test, on theta(t) as it streams in:
//   omega is fitted (least squares) on consecutive blocks of block_s seconds; over the last
//   `blocks` blocks (an even number), d = mean(second half) - mean(first half) of the block
//   slopes; omega is stationary when |d| <= z * s * sqrt(4 / blocks) + max(rel_tol |mean|, abs_tol),
//   s being the pooled standard deviation of the slopes within each half.
// A relaxation shows as a difference between the halves that the block-to-block scatter cannot
// explain; the tolerance terms keep a noise-free (quantised, jammed) vane from never passing.
// Memory is fixed (a small array of block slopes); each sample is O(1).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace rheovane::daemon::acq {

struct SettleOptions {
  bool stationary_test = true;  // false: the settle time is a fixed wait (the skeleton's rule)
  double min_s = 0.0;           // never start acquiring before this (after the setpoint change)
  double block_s = 0.1;
  int blocks = 6;               // even, <= max_blocks
  double z = 2.0;
  double rel_tol = 0.03;
  double abs_tol_rad_s = 0.01;
  // Early end of the dwell: stop once omega's standard error (converged blocking estimate) is
  // below this, after at least min_dwell_s. 0 disables it.
  double target_stderr_rad_s = 0.0;
  double min_dwell_s = 0.5;
  // Only trust the error bar once the blocking estimate has converged (the record is long
  // against omega's correlation time); otherwise the standard error is an underestimate.
  bool early_end_needs_converged = true;
};

class StationarityTest {
 public:
  static constexpr int max_blocks = 16;

  explicit StationarityTest(const SettleOptions& o = {}) : o_(o) {}
  void reset(const SettleOptions& o) {
    o_ = o;
    count_ = 0;
    open_ = false;
  }

  void add(double t, double theta, bool valid) {
    if (!valid || !std::isfinite(t) || !std::isfinite(theta)) return;
    if (!open_) start_block(t, theta);
    if (t - t_start_ >= o_.block_s) {
      close_block();
      start_block(t, theta);
    }
    const double x = t - t_start_, y = theta - y_start_;
    n_ += 1.0;
    sx_ += x;
    sy_ += y;
    sxx_ += x * x;
    sxy_ += x * y;
  }

  [[nodiscard]] bool stationary() const {
    const int k = effective_blocks();
    if (count_ < k) return false;
    const int h = k / 2;
    double m1 = 0, m2 = 0;
    for (int i = 0; i < h; ++i) {
      m1 += slope(k - 1 - i - h);
      m2 += slope(k - 1 - i);
    }
    m1 /= h;
    m2 /= h;
    double ss = 0;
    for (int i = 0; i < h; ++i) {
      ss += std::pow(slope(k - 1 - i - h) - m1, 2) + std::pow(slope(k - 1 - i) - m2, 2);
    }
    const double s = std::sqrt(ss / std::max(1, k - 2));
    const double mean = 0.5 * (m1 + m2);
    const double threshold = o_.z * s * std::sqrt(4.0 / k) + std::max(o_.rel_tol * std::abs(mean), o_.abs_tol_rad_s);
    return std::abs(m2 - m1) <= threshold;
  }
  // The newest complete block's slope (rad/s), 0 before the first block closes.
  [[nodiscard]] double last_omega() const {
    return count_ > 0 ? slopes_[static_cast<std::size_t>((count_ - 1) % max_blocks)] : 0.0;
  }
  [[nodiscard]] int blocks_done() const { return count_; }

 private:
  [[nodiscard]] int effective_blocks() const {
    int k = std::min(std::max(o_.blocks, 2), max_blocks);
    return k - (k % 2);
  }
  // i-th of the last effective_blocks() slopes, oldest first (needs count_ >= that many).
  [[nodiscard]] double slope(int i) const {
    const int k = effective_blocks();
    const int newest = (count_ - 1) % max_blocks;
    const int idx = ((newest - (k - 1 - i)) % max_blocks + max_blocks) % max_blocks;
    return slopes_[static_cast<std::size_t>(idx)];
  }
  void start_block(double t, double theta) {
    open_ = true;
    t_start_ = t;
    y_start_ = theta;
    n_ = sx_ = sy_ = sxx_ = sxy_ = 0.0;
  }
  void close_block() {
    const double den = n_ * sxx_ - sx_ * sx_;
    if (n_ < 3 || !(den > 0)) return;  // too few samples in this block: it does not count
    slopes_[static_cast<std::size_t>(count_ % max_blocks)] = (n_ * sxy_ - sx_ * sy_) / den;
    ++count_;
  }

  SettleOptions o_;
  std::array<double, max_blocks> slopes_{};
  int count_ = 0;
  bool open_ = false;
  double t_start_ = 0, y_start_ = 0, n_ = 0, sx_ = 0, sy_ = 0, sxx_ = 0, sxy_ = 0;
};

}  // namespace rheovane::daemon::acq
