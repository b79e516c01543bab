#pragma once
// Internal: choice of the blocking level for the slope's standard error. Shared by the batch
// and the streaming omega estimators so that both make the same decision on the same data.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "rheovane/analysis/omega.hpp"

namespace rheovane::analysis::detail {

// The batch estimator on valid samples already in time order and unwrapped.
OmegaEstimate estimate_from_clean(std::span<const double> t, std::span<const double> y, const OmegaOptions& options);

// Batch means of the slope: least-squares slopes of consecutive blocks of 2^k samples (aligned at
// the first sample), merged pairwise as a binary counter with centred sums (Chan's update), so a
// sample costs O(1) amortised and the batch and streaming estimators share one arithmetic. Its
// standard error stays right when the noise is in the velocity itself (theta integrates it) and
// the residuals of the straight line stay correlated over the whole record.
class SlopeLadder {
 public:
  void push(double t, double y) { climb(0, Block{1.0, t, y, 0.0, 0.0}); }

  // Standard error of the mean block slope at the largest block size (>= 4 samples) that still
  // has at least min_blocks full blocks, widened by (1 + 2 rho_1) when neighbouring blocks
  // correlate. 0 when there are too few blocks.
  double stderr_of_mean(std::size_t min_blocks, std::size_t* block_size = nullptr) const {
    const std::size_t need = std::max<std::size_t>(min_blocks, 3);
    std::size_t k = 0;
    for (std::size_t j = 2; j < stats_.size(); ++j)
      if (stats_[j].count >= need) k = j;
    if (k == 0) return 0.0;
    const Stats& st = stats_[k];
    if (block_size) *block_size = std::size_t{1} << k;
    const double u = static_cast<double>(st.count);
    const double mean = st.sum / u;
    const double c0 = std::max(0.0, st.sum_sq - u * mean * mean);
    const double c1 = st.sum_lag - mean * ((st.sum - st.first) + (st.sum - st.last)) + (u - 1.0) * mean * mean;
    const double rho1 = c0 > 0.0 ? c1 / c0 : 0.0;
    return std::sqrt(c0 / (u - 1.0) * std::max(1.0, 1.0 + 2.0 * rho1) / u);
  }

 private:
  struct Block {
    double n, tm, ym, sxx, sxy;  // count, means, centred sums
  };
  struct Stats {  // of block slopes, taken relative to the first one (shift-invariant sums)
    std::size_t count = 0;
    double ref = 0.0, sum = 0.0, sum_sq = 0.0, sum_lag = 0.0, first = 0.0, last = 0.0;
    void add(double slope) {
      if (count == 0) ref = slope;
      const double s = slope - ref;
      if (count == 0) first = s;
      else sum_lag += s * last;
      last = s;
      sum += s;
      sum_sq += s * s;
      ++count;
    }
  };

  static Block merge(const Block& a, const Block& b) {
    const double n = a.n + b.n, dt = b.tm - a.tm, dy = b.ym - a.ym, w = a.n * b.n / n;
    return {n, a.tm + dt * b.n / n, a.ym + dy * b.n / n, a.sxx + b.sxx + dt * dt * w, a.sxy + b.sxy + dt * dy * w};
  }

  void climb(std::size_t level, Block b) {
    for (;;) {
      if (open_.size() <= level) {
        open_.resize(level + 1);
        has_.resize(level + 1, false);
        stats_.resize(level + 1);
      }
      if (level >= 2 && b.sxx > 0.0) stats_[level].add(b.sxy / b.sxx);
      if (!has_[level]) {
        open_[level] = b;
        has_[level] = true;
        return;
      }
      b = merge(open_[level], b);
      has_[level] = false;
      ++level;
    }
  }

  std::vector<Block> open_;
  std::vector<bool> has_;
  std::vector<Stats> stats_;
};

struct BlockLevel {
  std::size_t block_size = 1;  // samples per block, 2^k
  std::size_t blocks = 0;      // m = ceil(n / block_size), the trailing partial block included
  double sum_sq = 0.0;         // sum over blocks of (sum of u_i in the block)^2
};

struct BlockChoice {
  double variance_sum = 0.0;  // the chosen level's m/(m-2) * sum_sq (variance of sum u_i)
  std::size_t block_size = 1;
  bool converged = false;
};

inline double level_variance(const BlockLevel& l) {
  const double m = static_cast<double>(l.blocks);
  return m > 2.0 ? l.sum_sq * m / (m - 2.0) : l.sum_sq;
}

// levels[k] has block size 2^k. Picks the smallest k with B^3 > 2 n (V_k / V_0)^2 among levels
// with at least min_blocks blocks; if none qualifies, the largest such level, not converged.
inline BlockChoice choose_block_level(const std::vector<BlockLevel>& levels, std::size_t n,
                                      std::size_t min_blocks) {
  BlockChoice c;
  if (levels.empty()) return c;
  const double v0 = level_variance(levels[0]);
  c.variance_sum = v0;
  c.block_size = 1;
  if (!(v0 > 0.0)) {
    c.converged = true;  // exact fit: nothing to block
    return c;
  }
  const double nn = static_cast<double>(n);
  std::size_t last_usable = 0;
  for (std::size_t k = 0; k < levels.size(); ++k) {
    const auto& l = levels[k];
    if (k > 0 && l.blocks < min_blocks) break;
    last_usable = k;
    const double vk = level_variance(l);
    const double ratio = vk / v0;
    const double b = static_cast<double>(l.block_size);
    if (b * b * b > 2.0 * nn * ratio * ratio) {
      c.variance_sum = vk;
      c.block_size = l.block_size;
      c.converged = true;
      return c;
    }
  }
  c.variance_sum = level_variance(levels[last_usable]);
  c.block_size = levels[last_usable].block_size;
  c.converged = false;
  return c;
}

}  // namespace rheovane::analysis::detail
