#pragma once
// Internal: choice of the blocking level for the slope's standard error. Shared by the batch
// and the streaming omega estimators so that both make the same decision on the same data.
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "rheovane/analysis/omega.hpp"

namespace rheovane::analysis::detail {

// The batch estimator on valid samples already in time order and unwrapped.
OmegaEstimate estimate_from_clean(std::span<const double> t, std::span<const double> y, const OmegaOptions& options);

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
