// 1e8 samples streamed through StreamingOmega and StreamingWelch without holding them: checks
// the answers against the known truth and the process's memory against the data's size.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <random>
#include <string>

#include "rheovane/analysis/streaming.hpp"

using namespace rheovane::analysis;

namespace {

long rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

}  // namespace

TEST(StreamingHuge, HundredMillionSamples) {
  constexpr std::size_t n = 100'000'000;  // 800 MB per array if it were held
  const double fs = 10000.0, omega = 3.0, sigma = 1e-3;
  const long rss0 = rss_kib();
  StreamingOmega so;
  WelchOptions wo;
  wo.fs = fs;
  wo.nperseg = 4096;
  StreamingWelch sw(wo);
  std::mt19937_64 rng(1);
  // A cheap Gaussian-ish noise (sum of 4 uniforms, variance matched) keeps the test fast.
  const double scale = sigma * std::sqrt(3.0);
  auto noise = [&] {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53 + static_cast<double>(rng() >> 11) * 0x1.0p-53 +
                     static_cast<double>(rng() >> 11) * 0x1.0p-53 + static_cast<double>(rng() >> 11) * 0x1.0p-53;
    return (u - 2.0) * scale;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs;
    so.add(t, 1.0 + omega * t + noise());
    sw.add(std::sin(2.0 * 3.141592653589793 * 50.0 * t) + noise());
  }
  const long rss1 = rss_kib();
  const auto e = so.estimate();
  ASSERT_TRUE(e.ok);
  EXPECT_EQ(e.samples_used, n);
  // Expected slope error for white noise: sigma * sqrt(12 / n) / T.
  const double T = static_cast<double>(n - 1) / fs;
  const double expected_se = sigma * std::sqrt(12.0 / static_cast<double>(n)) / T;
  EXPECT_NEAR(e.stderr_rad_s / expected_se, 1.0, 0.35);
  EXPECT_LT(std::fabs(e.omega_rad_s - omega), 5.0 * e.stderr_rad_s);
  const auto s = sw.spectrum();
  EXPECT_EQ(s.segments, (n - 2048) / 2048);
  double total = 0;
  for (double p : s.power) total += p * fs / 4096.0;
  EXPECT_NEAR(total, 0.5 + sigma * sigma, 0.01);
  std::cout << "  rss before " << rss0 << " KiB, after " << rss1 << " KiB; omega " << e.omega_rad_s << " +- "
            << e.stderr_rad_s << " (expected se " << expected_se << ")\n";
  EXPECT_LT(rss1 - rss0, 64 * 1024);  // far below the 1.6 GB the samples would take
}
