// The start-up transient test (MSER-5) on synthetic series whose answer is known, and the block
// rates it is fed.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rheovane/campaign/transient.hpp"

namespace rheovane::campaign {
namespace {

std::vector<double> noise(std::size_t n, double sigma, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sigma);
  std::vector<double> v(n);
  for (double& x : v) x = g(rng);
  return v;
}

TEST(Transient, AStationarySeriesKeepsAlmostEverything) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const auto cut = mser_cut(noise(500, 1.0, seed), 5);
    ASSERT_TRUE(cut.has_value()) << seed;
    EXPECT_LT(*cut, 100u) << seed;  // at most a fifth, for white noise
  }
}

TEST(Transient, ADecayingStartIsCutNearWhereItHasDied) {
  // v(t) = 1 + 3 exp(-t / 20) + noise, blocks of 1: the excess is below the noise's block error by t ~ 60-90.
  for (unsigned seed = 1; seed <= 5; ++seed) {
    std::vector<double> v = noise(400, 0.3, seed);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] += 1.0 + 3.0 * std::exp(-static_cast<double>(i) / 20.0);
    const auto cut = mser_cut(v, 5);
    ASSERT_TRUE(cut.has_value()) << seed;
    EXPECT_GE(*cut, 30u) << seed;
    EXPECT_LE(*cut, 130u) << seed;
    EXPECT_EQ(*cut % 5, 0u);
  }
}

TEST(Transient, ASeriesStillDriftingAtItsEndHasNoCut) {
  std::vector<double> v = noise(300, 0.1, 7);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] += 5.0 - 0.05 * static_cast<double>(i);
  EXPECT_FALSE(mser_cut(v, 5).has_value());
}

TEST(Transient, TooFewBatchesHaveNoCut) {
  EXPECT_FALSE(mser_cut(noise(19, 1.0, 3), 5).has_value());
  EXPECT_TRUE(mser_cut(noise(20, 1.0, 3), 5).has_value());
}

TEST(Transient, BlockRatesAreExactMeansOfTheRate) {
  // x = 2 t + sin(2 pi t): over whole periods the mean rate is exactly 2.
  std::vector<double> t, x;
  for (int i = 0; i <= 1000; ++i) {
    t.push_back(0.01 * i);
    x.push_back(2.0 * t.back() + std::sin(2.0 * M_PI * t.back()));
  }
  const std::vector<double> r = block_rates(t, x, 1.0, 1.0);
  ASSERT_EQ(r.size(), 9u);  // from t = 1 to 10 in blocks of 1
  for (double v : r) EXPECT_NEAR(v, 2.0, 1e-9);
}

}  // namespace
}  // namespace rheovane::campaign
