#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include "rheovane/analysis/omega.hpp"

using namespace rheovane::analysis;

namespace {

Series line(std::size_t n, double dt, double omega, double theta0 = 0.0) {
  Series s;
  for (std::size_t i = 0; i < n; ++i) {
    s.t.push_back(static_cast<double>(i) * dt);
    s.v.push_back(theta0 + omega * static_cast<double>(i) * dt);
  }
  return s;
}

}  // namespace

TEST(Omega, ExactLine) {
  const auto e = estimate_omega(line(1000, 1e-3, 2.5, 0.3));
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR(e.omega_rad_s, 2.5, 1e-12);
  EXPECT_LT(e.stderr_rad_s, 1e-10);
  EXPECT_FALSE(e.stalled);
  EXPECT_EQ(e.samples_used, 1000u);
}

TEST(Omega, ConstantThetaIsStalled) {
  const auto e = estimate_omega(line(500, 1e-3, 0.0, 1.234));
  ASSERT_TRUE(e.ok);
  EXPECT_EQ(e.omega_rad_s, 0.0);
  EXPECT_EQ(e.stderr_rad_s, 0.0);
  EXPECT_TRUE(e.stalled);
}

TEST(Omega, SingleSampleAndZeroSpanAreNotOk) {
  EXPECT_FALSE(estimate_omega(line(1, 1e-3, 1.0)).ok);
  EXPECT_FALSE(estimate_omega(line(2, 1e-3, 1.0)).ok);
  EXPECT_FALSE(estimate_omega(Series{}).ok);
  Series s;
  s.t = {1.0, 1.0, 1.0, 1.0};
  s.v = {0.0, 1.0, 2.0, 3.0};
  const auto e = estimate_omega(s);
  EXPECT_FALSE(e.ok);
  EXPECT_EQ(e.samples_used, 4u);
}

TEST(Omega, WindingManyTurnsWrapped) {
  // 50 rad/s for 200 s = ~1600 turns, sampled at 1 kHz, wrapped to [0, 2 pi).
  const double two_pi = 2.0 * std::numbers::pi;
  Series s = line(200000, 1e-3, 50.0, 0.1);
  for (auto& v : s.v) v = std::fmod(v, two_pi);
  OmegaOptions o;
  o.wrap_period_rad = two_pi;
  const auto e = estimate_omega(s, o);
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR(e.omega_rad_s, 50.0, 1e-9);
  // Negative rotation too.
  Series r = line(20000, 1e-3, -30.0, 0.0);
  for (auto& v : r.v) v = std::fmod(std::fmod(v, two_pi) + two_pi, two_pi);
  EXPECT_NEAR(estimate_omega(r, o).omega_rad_s, -30.0, 1e-9);
  // Unwrapped input with a huge offset (many turns already).
  Series big = line(10000, 1e-3, 3.0, 1e6);
  EXPECT_NEAR(estimate_omega(big).omega_rad_s, 3.0, 1e-6);
}

TEST(Omega, FlaggedNaNAndGapsIgnored) {
  Series s = line(1000, 1e-2, 1.5);
  s.valid.assign(s.size(), 1);
  for (std::size_t i = 100; i < 200; ++i) {
    s.v[i] = 1e9;  // garbage in a flagged stretch
    s.valid[i] = 0;
  }
  s.v[500] = std::nan("");
  s.t[600] = std::nan("");
  const auto e = estimate_omega(s);
  ASSERT_TRUE(e.ok);
  EXPECT_EQ(e.samples_used, 898u);
  EXPECT_NEAR(e.omega_rad_s, 1.5, 1e-12);
}

TEST(Omega, NonUniformAndUnsortedTimestamps) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  Series s;
  for (int i = 0; i < 2000; ++i) {
    const double t = u(rng);
    s.t.push_back(t);
    s.v.push_back(0.7 - 4.0 * t);
  }
  const auto e = estimate_omega(s);
  EXPECT_NEAR(e.omega_rad_s, -4.0, 1e-12);
}

TEST(Omega, WhiteNoiseErrorMatchesTextbook) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 0.01);
  Series s = line(20000, 1e-3, 2.0);
  for (auto& v : s.v) v += g(rng);
  const auto e = estimate_omega(s);
  EXPECT_NEAR(e.stderr_rad_s / e.naive_stderr_rad_s, 1.0, 0.35);
  EXPECT_TRUE(e.stderr_converged);
  EXPECT_LT(std::fabs(e.omega_rad_s - 2.0), 4.0 * e.stderr_rad_s);
}

TEST(Omega, CorrelatedNoiseErrorBarsAreHonest) {
  // AR(1) residuals with correlation 0.95 (correlation time ~40 samples): the textbook error is
  // too small by ~sqrt(39); the blocked error must cover the truth at about the nominal rate.
  std::mt19937_64 rng(2026);
  std::normal_distribution<double> g(0.0, 1.0);
  const int trials = 300;
  int covered = 0, covered_naive = 0;
  double sum_se = 0.0, sum_err2 = 0.0;
  for (int k = 0; k < trials; ++k) {
    Series s = line(8192, 1e-3, 2.0);
    double ar = 0.0;
    for (auto& v : s.v) {
      ar = 0.95 * ar + 0.003 * g(rng);
      v += ar;
    }
    const auto e = estimate_omega(s);
    const double err = e.omega_rad_s - 2.0;
    covered += std::fabs(err) < 2.0 * e.stderr_rad_s;
    covered_naive += std::fabs(err) < 2.0 * e.naive_stderr_rad_s;
    sum_se += e.stderr_rad_s;
    sum_err2 += err * err;
  }
  const double rms = std::sqrt(sum_err2 / trials), mean_se = sum_se / trials;
  std::cout << "  coverage (2 se) blocked " << covered << "/" << trials << ", textbook " << covered_naive << "/"
            << trials << "; mean se / rms error " << mean_se / rms << "\n";
  EXPECT_GT(covered, static_cast<int>(0.88 * trials)) << "coverage " << covered << "/" << trials;
  EXPECT_LT(covered_naive, static_cast<int>(0.6 * trials));
  EXPECT_GT(mean_se / rms, 0.8);
  EXPECT_LT(mean_se / rms, 1.35);
}

TEST(Omega, StallDetection) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.01);
  Series s = line(1000, 1e-2, 1e-5);
  for (auto& v : s.v) v += g(rng);
  EXPECT_TRUE(estimate_omega(s).stalled);
  OmegaOptions o;
  o.stall_threshold_rad_s = 0.1;
  Series m = line(1000, 1e-2, 0.05);
  EXPECT_TRUE(estimate_omega(m, o).stalled);
  EXPECT_FALSE(estimate_omega(m).stalled);
}

TEST(Omega, InstantaneousOmegaFollowsARamp) {
  // theta = 0.5 a t^2: omega(t) = a t. Non-uniform times, one flagged sample.
  Series s;
  const double a = 3.0;
  for (int i = 0; i < 5000; ++i) {
    const double t = i * 1e-3 + (i % 3) * 2e-4;
    s.t.push_back(t);
    s.v.push_back(0.5 * a * t * t);
  }
  s.valid.assign(s.size(), 1);
  s.valid[2500] = 0;
  const Series w = instantaneous_omega(s, 0.05);
  ASSERT_EQ(w.size(), s.size());
  EXPECT_EQ(w.valid[2500], 0);
  for (std::size_t i = 100; i < 4900; i += 97) {
    if (i == 2500) continue;
    ASSERT_EQ(w.valid[i], 1);
    EXPECT_NEAR(w.v[i], a * s.t[i], 2e-3) << i;
  }
  EXPECT_THROW(instantaneous_omega(s, 0.0), std::invalid_argument);
}

TEST(Omega, InstantaneousOmegaUnwraps) {
  const double two_pi = 2.0 * std::numbers::pi;
  Series s = line(20000, 1e-3, 40.0, 0.0);
  for (auto& v : s.v) v = std::fmod(v, two_pi);
  OmegaOptions o;
  o.wrap_period_rad = two_pi;
  const Series w = instantaneous_omega(s, 0.02, o);
  for (std::size_t i = 0; i < w.size(); i += 501) {
    ASSERT_EQ(w.valid[i], 1);
    EXPECT_NEAR(w.v[i], 40.0, 1e-6);
  }
}

TEST(Omega, UnwrapHelper) {
  const double p = 2.0 * std::numbers::pi;
  const std::vector<double> wrapped = {6.0, 0.1, 0.5, 6.2, std::nan(""), 5.9};
  const auto u = unwrap(wrapped, p);
  EXPECT_NEAR(u[1], 0.1 + p, 1e-12);
  EXPECT_NEAR(u[3], 6.2, 1e-12);
  EXPECT_TRUE(std::isnan(u[4]));
  EXPECT_NEAR(u[5], 5.9, 1e-12);
}

TEST(Omega, UnwrapsAcrossAGapLongerThanHalfATurn) {
  // 40 rad/s at 1 kHz, wrapped; a 0.2 s hole (8 rad, more than a turn) in the record.
  const double two_pi = 2.0 * std::numbers::pi;
  Series s;
  for (int i = 0; i < 3000; ++i) {
    if (i >= 1000 && i < 1200) continue;
    const double t = i * 1e-3;
    s.t.push_back(t);
    s.v.push_back(std::fmod(40.0 * t, two_pi));
  }
  OmegaOptions o;
  o.wrap_period_rad = two_pi;
  const auto e = estimate_omega(s, o);
  EXPECT_NEAR(e.omega_rad_s, 40.0, 1e-9);
  // The same hole made of flagged samples.
  Series f;
  for (int i = 0; i < 3000; ++i) {
    f.t.push_back(i * 1e-3);
    f.v.push_back(std::fmod(40.0 * i * 1e-3, two_pi));
    f.valid.push_back(i >= 1000 && i < 1200 ? 0 : 1);
  }
  EXPECT_NEAR(estimate_omega(f, o).omega_rad_s, 40.0, 1e-9);
  const Series w = instantaneous_omega(f, 0.5, o);
  EXPECT_NEAR(w.v[1300], 40.0, 1e-9);
}
