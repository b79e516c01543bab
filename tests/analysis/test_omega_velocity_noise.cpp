// omega's error bar when the noise is in the velocity itself: the vane's stick-slip makes
// omega(t) fluctuate with a correlation time, and theta integrates it, so the straight line's
// residuals stay correlated over the whole record. The bar must still cover the truth.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/streaming.hpp"

using namespace rheovane::analysis;

namespace {

// theta(t) at rate_hz for duration_s: omega (1 + eta), eta an Ornstein-Uhlenbeck process of
// relative size sigma and correlation time tau_s; the encoder quantises to counts per turn.
Series integrated_ou(double omega, double sigma, double tau_s, double rate_hz, double duration_s, double counts,
                     std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss;
  const double dt = 1.0 / rate_hz, a = std::exp(-dt / tau_s);
  const double step = 2 * std::numbers::pi / counts;
  Series s;
  double theta = 0.0, eta = sigma * gauss(rng);
  for (int i = 0; i < static_cast<int>(duration_s * rate_hz); ++i) {
    s.t.push_back(i * dt);
    s.v.push_back(std::floor(theta / step) * step);
    eta = a * eta + std::sqrt(1 - a * a) * sigma * gauss(rng);
    theta += omega * (1 + eta) * dt;
  }
  return s;
}

}  // namespace

TEST(OmegaVelocityNoise, TwoErrorBarsCoverTheTruthMostOfTheTime) {
  const double omega = 0.12;
  int covered = 0, covered_naive = 0;
  const int trials = 200;
  for (int k = 0; k < trials; ++k) {
    const Series s = integrated_ou(omega, 0.08, 0.1, 200, 10, 4096, 1000 + k);
    const OmegaEstimate e = estimate_omega(s);
    ASSERT_TRUE(e.ok);
    covered += std::fabs(e.omega_rad_s - omega) < 2 * e.stderr_rad_s;
    covered_naive += std::fabs(e.omega_rad_s - omega) < 2 * e.naive_stderr_rad_s;
  }
  // Nominal 95%; short records (50 correlation times) give somewhat less.
  EXPECT_GE(covered, static_cast<int>(0.85 * trials)) << "covered " << covered << "/" << trials;
  EXPECT_LT(covered_naive, static_cast<int>(0.6 * trials)) << "the textbook bar is too narrow here";
}

TEST(OmegaVelocityNoise, StreamingAgreesWithBatchOnThisNoiseToo) {
  const Series s = integrated_ou(0.12, 0.08, 0.1, 200, 400, 4096, 7);  // 80000 samples: past the buffer
  StreamingOmega live;
  live.add(s);
  const OmegaEstimate a = live.estimate(), b = estimate_omega(s);
  EXPECT_NEAR(a.omega_rad_s, b.omega_rad_s, 1e-9 * std::fabs(b.omega_rad_s));
  EXPECT_NEAR(a.stderr_rad_s, b.stderr_rad_s, 1e-6 * b.stderr_rad_s);
  EXPECT_EQ(a.block_size, b.block_size);
}
