#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rheovane/daemon/acq_settle.hpp"

using rheovane::daemon::acq::SettleOptions;
using rheovane::daemon::acq::StationarityTest;

namespace {

// theta(t) of a vane whose omega relaxes from w0 to w1 with time constant tau, plus white
// angle noise: the surrogate's picture of a setpoint change.
struct Relaxing {
  double w0, w1, tau, noise;
  std::mt19937_64 rng{7};
  double theta(double t) {
    const double mean = w1 * t + (w0 - w1) * tau * (1.0 - std::exp(-t / tau));
    return mean + std::normal_distribution<double>(0.0, noise)(rng);
  }
};

// Time at which the test first says stationary (or -1).
double first_stationary(Relaxing r, double rate_hz, double t_end) {
  StationarityTest st{SettleOptions{}};
  for (int i = 0; i * (1.0 / rate_hz) <= t_end; ++i) {
    const double t = i / rate_hz;
    st.add(t, r.theta(t), true);
    if (st.stationary()) return t;
  }
  return -1.0;
}

}  // namespace

TEST(StationarityTest, ARelaxingVaneIsNotStationaryUntilItHasSettled) {
  // From 0 to 1 rad/s with tau = 0.3 s: the first 0.6 s (the 6 blocks the test needs) are all
  // transient, and by 4 tau the remaining drift is within the tolerance.
  const double t = first_stationary({0.0, 1.0, 0.3, 1e-4}, 1000.0, 5.0);
  EXPECT_GT(t, 0.8);
  EXPECT_LT(t, 2.5);
}

TEST(StationarityTest, ASteadyVaneIsStationaryOnceItsBlocksAreIn) {
  const double t = first_stationary({1.0, 1.0, 0.3, 1e-3}, 1000.0, 5.0);
  EXPECT_NEAR(t, 0.6, 0.05);
}

TEST(StationarityTest, AJammedVaneIsStationary) {
  const double t = first_stationary({0.0, 0.0, 0.3, 0.0}, 200.0, 5.0);
  EXPECT_GT(t, 0.0);
  EXPECT_LT(t, 0.7);
}

TEST(StationarityTest, FlaggedSamplesAreIgnored) {
  StationarityTest st{SettleOptions{}};
  for (int i = 0; i < 2000; ++i) st.add(i * 1e-3, i % 3 == 0 ? 1e9 : i * 1e-3, i % 3 != 0);
  EXPECT_TRUE(st.stationary());
  EXPECT_NEAR(st.last_omega(), 1.0, 1e-9);
}
