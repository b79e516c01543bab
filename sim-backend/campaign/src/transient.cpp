#include "rheovane/campaign/transient.hpp"

#include <algorithm>

namespace rheovane::campaign {

std::optional<std::size_t> mser_cut(std::span<const double> y, std::size_t batch) {
  if (batch == 0) batch = 1;
  const std::size_t m = y.size() / batch;
  if (m < 4) return std::nullopt;
  std::vector<double> means(m, 0.0);
  for (std::size_t j = 0; j < m; ++j) {
    for (std::size_t i = 0; i < batch; ++i) means[j] += y[j * batch + i];
    means[j] /= static_cast<double>(batch);
  }
  // Suffix sums give every truncation's mean and spread in one pass from the end. The search
  // stops at half the batches: past it the statistic drops on the few batches left (MSER's end
  // effect), and a minimum on that edge means the series is still drifting.
  const std::size_t last = m / 2;
  double sum = 0.0, sum2 = 0.0;
  std::size_t best = last;
  double best_value = -1.0;
  for (std::size_t d = m; d-- > 0;) {
    sum += means[d];
    sum2 += means[d] * means[d];
    if (d > last) continue;
    const double n = static_cast<double>(m - d);
    const double ss = std::max(0.0, sum2 - sum * sum / n);
    const double value = ss / (n * n);
    if (best_value < 0.0 || value <= best_value) {  // ties go to the smaller cut
      best = d;
      best_value = value;
    }
  }
  if (best == last) return std::nullopt;
  return best * batch;
}

std::vector<double> block_rates(std::span<const double> t, std::span<const double> x, double t0, double block) {
  std::vector<double> out;
  std::size_t i = 0;
  while (i < t.size() && t[i] < t0) ++i;
  if (i >= t.size() || block <= 0.0) return out;
  std::size_t k = 1;
  std::size_t from = i;
  for (; i < t.size(); ++i) {
    if (t[i] < t0 + static_cast<double>(k) * block - 1e-9 * block) continue;
    const double span = t[i] - t[from];
    if (span > 0.0) out.push_back((x[i] - x[from]) / span);
    from = i;
    ++k;
  }
  return out;
}

}  // namespace rheovane::campaign
