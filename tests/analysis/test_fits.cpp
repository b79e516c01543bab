#include <gtest/gtest.h>

#include <cmath>

#include "rheovane/analysis/fits.hpp"

using namespace rheovane::analysis;

TEST(Fits, LineExactAndWeighted) {
  const std::vector<double> x = {1, 2, 3, 4, 5}, y = {3, 5, 7, 9, 11};
  const auto f = fit_line(x, y);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.slope, 2.0, 1e-12);
  EXPECT_NEAR(f.intercept, 1.0, 1e-12);
  EXPECT_FALSE(f.weighted);
  const std::vector<double> e = {0.1, 0.1, 0.1, 0.1, 0.1};
  const auto w = fit_line(x, y, e);
  EXPECT_TRUE(w.weighted);
  EXPECT_NEAR(w.slope_err, 0.1 / std::sqrt(10.0), 1e-12);
  EXPECT_FALSE(fit_line(std::vector<double>{1, 1, 1}, std::vector<double>{1, 2, 3}).ok);
}

TEST(Fits, RatioVsRestitutionAndOmegaMaxVsAmplitude) {
  const std::vector<double> e = {0.3, 0.5, 0.7, 0.9};
  std::vector<double> r;
  for (double v : e) r.push_back(1.2 + 0.4 / (1 - v * v));
  const auto f = fit_ratio_vs_restitution(e, r);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.slope, 0.4, 1e-12);
  EXPECT_NEAR(f.intercept, 1.2, 1e-12);
  const std::vector<double> A = {0.5e-3, 1e-3, 2e-3}, w = {1.0, 2.0, 4.0};
  const auto p = fit_omega_max_vs_amplitude(A, w);
  ASSERT_TRUE(p.ok);
  EXPECT_NEAR(p.slope, 2000.0, 1e-9);
  EXPECT_EQ(p.intercept, 0.0);
}
