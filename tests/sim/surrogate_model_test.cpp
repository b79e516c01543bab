#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "rheovane/sim/surrogate_model.hpp"

using namespace rheovane::sim;

namespace {
double f1_of(double a_mm) { return std::sqrt(9.81 / (a_mm * 1e-3)) / (2 * std::numbers::pi); }
}  // namespace

TEST(SurrogateModel, JammedBelowTheOnset) {
  SurrogateParams p;
  for (double a : {0.014e-3, 0.026e-3, 0.053e-3}) {
    const double f1 = onset_frequency_hz(a, p.g);
    EXPECT_NEAR(f1, f1_of(a * 1e3), 1e-9);
    EXPECT_EQ(steady_omega(p, 0.99 * f1, a, 3.0), 0.0);
    EXPECT_GT(steady_omega(p, 1.2 * f1, a, 3.0), 0.0);
  }
}

TEST(SurrogateModel, PlateauIsBTimesA) {
  SurrogateParams p;
  const double a = 0.026e-3;
  double best = 0;
  for (double x = 1.0; x < 6.0; x += 0.01) best = std::max(best, steady_omega(p, x * onset_frequency_hz(a, p.g), a, 3.0));
  EXPECT_NEAR(best, 4.66 * 0.026, 0.03 * 4.66 * 0.026);
}

TEST(SurrogateModel, RecoveryAtHalfNearF2PerMaterial) {
  for (const char* m : {"steel", "glass", "delrin"}) {
    SurrogateParams p;
    p.f2_over_f1 = default_f2_over_f1(m);
    const double a = 0.026e-3;
    const double f1 = onset_frequency_hz(a, p.g);
    EXPECT_NEAR(fluidity(p, p.f2_over_f1 * f1, a), 0.5, 0.02) << m;
  }
  EXPECT_DOUBLE_EQ(default_f2_over_f1("steel"), 3.5);
  EXPECT_DOUBLE_EQ(default_f2_over_f1("glass"), 5.0);
}

TEST(SurrogateModel, NoMotionWithoutDriveOrTorque) {
  SurrogateParams p;
  EXPECT_EQ(steady_omega(p, 300.0, 0.0, 3.0), 0.0);
  EXPECT_EQ(steady_omega(p, 300.0, 0.026e-3, 0.0), 0.0);
  EXPECT_EQ(steady_omega(p, 0.0, 0.026e-3, 3.0), 0.0);
}
