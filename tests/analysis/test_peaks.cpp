#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "rheovane/analysis/peaks.hpp"

using namespace rheovane::analysis;

namespace {

std::vector<double> signal(double fs, std::size_t n, double f, double a1, double a_half, double noise, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    x[i] = a1 * std::sin(2 * std::numbers::pi * f * t) + a_half * std::sin(std::numbers::pi * f * t + 0.3) + g(rng);
  }
  return x;
}

}  // namespace

TEST(Peaks, ToneOnABinAndBetweenBins) {
  const double fs = 1000;
  WelchOptions o;
  o.fs = fs;
  o.nperseg = 1000;  // 1 Hz bins
  for (double f : {50.0, 50.5}) {
    SCOPED_TRACE(f);
    const auto x = signal(fs, 100000, f, 1.0, 0.0, 0.01, 1);
    const auto s = welch(x, o);
    const auto r = find_drive_peaks(s, f, 3);
    ASSERT_EQ(r.harmonics.size(), 3u);
    // A sine of amplitude 1 carries 0.5 (units^2); the +-2-bin Hann integral catches ~all of it.
    EXPECT_NEAR(r.harmonics[0].power, 0.5, 0.5 * (f == 50.0 ? 0.01 : 0.06));
    EXPECT_GT(r.harmonics[0].significance, 1e4);
    EXPECT_LT(r.harmonics[1].significance, 4.0);
    EXPECT_LT(r.period_doubling_index, 1e-3);
  }
}

TEST(Peaks, PeriodDoublingIndex) {
  const double fs = 2000, f = 40;
  WelchOptions o;
  o.fs = fs;
  o.nperseg = 2000;
  const auto s = welch(signal(fs, 200000, f, 1.0, 0.5, 0.01, 2), o);
  const auto r = find_drive_peaks(s, f, 4);
  ASSERT_EQ(r.subharmonics.size(), 4u);
  EXPECT_NEAR(r.subharmonics[0].frequency_hz, 20.0, 1e-12);
  EXPECT_GT(r.subharmonics[0].significance, 1e3);
  EXPECT_NEAR(r.period_doubling_index, 0.25, 0.02);  // (0.5^2/2) / (1^2/2)
}

TEST(Peaks, NoiseOnlyIsNotSignificant) {
  const double fs = 1000;
  WelchOptions o;
  o.fs = fs;
  o.nperseg = 500;
  const auto s = welch(signal(fs, 200000, 30, 0.0, 0.0, 1.0, 3), o);
  const auto r = find_drive_peaks(s, 30, 4);
  for (const auto& p : r.harmonics) {
    EXPECT_GT(p.significance, 0.5);
    EXPECT_LT(p.significance, 2.0);
  }
}

TEST(Peaks, LinesAboveNyquistAreDropped) {
  WelchOptions o;
  o.fs = 100;
  o.nperseg = 100;
  const auto s = welch(signal(100, 10000, 20, 1.0, 0.0, 0.01, 4), o);
  const auto r = find_drive_peaks(s, 20, 4);
  EXPECT_EQ(r.harmonics.size(), 2u);     // 20, 40 (60, 80 > 50)
  EXPECT_EQ(r.subharmonics.size(), 3u);  // 10, 30, 50
  EXPECT_TRUE(find_drive_peaks(s, 0.0).harmonics.empty());
}

TEST(Peaks, SpectralClassificationFollowsPeriodDoubling) {
  const double fs = 2000, f = 40;
  WelchOptions o;
  o.fs = fs;
  o.nperseg = 2000;
  const auto doubled = find_drive_peaks(welch(signal(fs, 100000, f, 1.0, 0.3, 0.01, 5), o), f);
  const auto plain = find_drive_peaks(welch(signal(fs, 100000, f, 1.0, 0.0, 0.01, 6), o), f);
  EXPECT_EQ(classify_spectrum(doubled), Regime::fluidized);
  EXPECT_EQ(classify_spectrum(plain), Regime::frictional);
  EXPECT_EQ(classify_spectrum(PeakReport{}), Regime::frictional);
}
