#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "rheovane/analysis/welch.hpp"

using namespace rheovane::analysis;

namespace {

nlohmann::json load_golden() {
  std::ifstream in(std::string(RHEOVANE_SOURCE_DIR) + "/tests/analysis/golden/welch_cases.json");
  EXPECT_TRUE(in.good()) << "golden file missing; run tests/analysis/golden/make_golden.py";
  return nlohmann::json::parse(in);
}

WelchOptions options_of(const nlohmann::json& c) {
  WelchOptions o;
  o.fs = c.at("fs").get<double>();
  o.nperseg = c.at("nperseg").get<std::size_t>();
  if (!c.at("noverlap").is_null()) o.noverlap = c.at("noverlap").get<std::size_t>();
  o.window = parse_window(c.at("window").get<std::string>());
  o.detrend = parse_detrend(c.at("detrend").get<std::string>());
  o.scaling = parse_scaling(c.at("scaling").get<std::string>());
  return o;
}

}  // namespace

TEST(Welch, EqualsScipyGoldenFiles) {
  const auto g = load_golden();
  const double rtol = g.at("tolerance").at("rtol").get<double>();
  const double atol_rel = g.at("tolerance").at("atol_rel_max").get<double>();
  ASSERT_GE(g.at("cases").size(), 10u);
  for (const auto& c : g.at("cases")) {
    SCOPED_TRACE(c.at("name").get<std::string>());
    const auto x = g.at("inputs").at(c.at("input").get<std::string>()).get<std::vector<double>>();
    const auto f = c.at("f").get<std::vector<double>>();
    const auto p = c.at("p").get<std::vector<double>>();
    const Spectrum s = welch(x, options_of(c));
    ASSERT_EQ(s.frequency_hz.size(), f.size());
    ASSERT_EQ(s.power.size(), p.size());
    double pmax = 0.0;
    for (double v : p) pmax = std::max(pmax, std::fabs(v));
    double worst = 0.0;  // largest relative difference over bins above 1e-6 of the peak
    for (std::size_t k = 0; k < f.size(); ++k) {
      if (std::fabs(p[k]) > 1e-6 * pmax) worst = std::max(worst, std::fabs(s.power[k] - p[k]) / std::fabs(p[k]));
      EXPECT_NEAR(s.frequency_hz[k], f[k], 1e-12 * std::max(1.0, std::fabs(f[k]))) << "bin " << k;
      EXPECT_NEAR(s.power[k], p[k], rtol * std::fabs(p[k]) + atol_rel * pmax) << "bin " << k;
    }
    std::cout << "  " << c.at("name").get<std::string>() << ": segments " << s.segments
              << ", worst relative difference " << worst << "\n";
  }
}

TEST(Welch, RejectsBadOptionsByName) {
  std::vector<double> x(100, 1.0);
  WelchOptions o;
  o.fs = 0;
  try {
    welch(x, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fs"), std::string::npos);
  }
  o = {};
  o.nperseg = 0;
  EXPECT_THROW(welch(x, o), std::invalid_argument);
  o = {};
  o.nperseg = 32;
  o.noverlap = 32;
  try {
    welch(x, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("noverlap"), std::string::npos);
  }
  // Shorter input: nperseg becomes 10, so an explicit noverlap of 20 is too large (as scipy).
  std::vector<double> shortx(10, 0.0);
  o = {};
  o.nperseg = 64;
  o.noverlap = 20;
  EXPECT_THROW(welch(shortx, o), std::invalid_argument);
}

TEST(Welch, ParsesScipyNames) {
  EXPECT_EQ(parse_window("hann"), Window::hann);
  EXPECT_EQ(parse_window("Hamming"), Window::hamming);
  EXPECT_EQ(parse_window("blackman"), Window::blackman);
  EXPECT_EQ(parse_window("boxcar"), Window::boxcar);
  EXPECT_THROW(parse_window("kaiser"), std::invalid_argument);
  EXPECT_EQ(parse_detrend("false"), Detrend::none);
  EXPECT_EQ(parse_detrend("none"), Detrend::none);
  EXPECT_EQ(parse_detrend("linear"), Detrend::linear);
  EXPECT_EQ(parse_detrend("constant"), Detrend::constant);
  EXPECT_THROW(parse_detrend("quadratic"), std::invalid_argument);
  EXPECT_EQ(parse_scaling("density"), Scaling::density);
  EXPECT_EQ(parse_scaling("spectrum"), Scaling::spectrum);
  EXPECT_THROW(parse_scaling("psd"), std::invalid_argument);
  for (auto w : {Window::hann, Window::hamming, Window::blackman, Window::boxcar})
    EXPECT_EQ(parse_window(to_string(w)), w);
}

TEST(Welch, EmptyInputGivesEmptySpectrum) {
  const Spectrum s = welch(std::vector<double>{}, WelchOptions{});
  EXPECT_TRUE(s.power.empty());
  EXPECT_EQ(s.segments, 0u);
}

TEST(Welch, ParsevalForWhiteNoiseDensity) {
  // The integral of a one-sided density equals the variance (mm^2 for a signal in mm).
  std::vector<double> x(1 << 16);
  std::uint64_t st = 12345;
  for (auto& v : x) {
    st = st * 6364136223846793005ULL + 1442695040888963407ULL;
    v = (static_cast<double>(st >> 11) / 9007199254740992.0 - 0.5) * std::sqrt(12.0);  // var 1
  }
  WelchOptions o;
  o.fs = 500;
  o.nperseg = 1024;
  const Spectrum s = welch(x, o);
  double integral = 0.0;
  for (double p : s.power) integral += p * (o.fs / 1024.0);
  EXPECT_NEAR(integral, 1.0, 0.03);
  EXPECT_EQ(s.segments, (x.size() - 512) / 512);
}

TEST(Welch, SeriesSkipsSegmentsWithFlaggedOrNaNSamples) {
  std::vector<double> x(4096);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.3 * static_cast<double>(i)) + 1e-3 * std::cos(1.7 * static_cast<double>(i * i));
  Series s;
  s.v = x;
  s.t.resize(x.size());
  WelchOptions o;
  o.nperseg = 256;
  const Spectrum all = welch(s, o);
  const Spectrum plain = welch(x, o);
  ASSERT_EQ(all.power, plain.power);  // all valid: identical
  s.valid.assign(x.size(), 1);
  s.valid[1000] = 0;
  s.v[3000] = std::nan("");
  const Spectrum some = welch(s, o);
  EXPECT_LT(some.segments, all.segments);
  for (double p : some.power) EXPECT_TRUE(std::isfinite(p));
  // The plain overload propagates NaN, as scipy does.
  std::vector<double> withnan = s.v;
  const Spectrum nanspec = welch(withnan, o);
  EXPECT_TRUE(std::isnan(nanspec.power[5]));
}

TEST(Welch, ThreadsShareThePlanCache) {
  std::vector<double> x(20000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.01 * static_cast<double>(i * i % 977));
  std::vector<std::vector<double>> ref;
  const std::size_t lens[] = {128, 200, 256, 333, 512, 1000, 1024, 4096};
  for (auto n : lens) {
    WelchOptions o;
    o.nperseg = n;
    ref.push_back(welch(x, o).power);
  }
  std::vector<std::thread> th;
  std::vector<int> bad(8, 0);
  for (int k = 0; k < 8; ++k) {
    th.emplace_back([&, k] {
      for (int rep = 0; rep < 20; ++rep) {
        const std::size_t idx = static_cast<std::size_t>((k + rep) % 8);
        WelchOptions o;
        o.nperseg = lens[idx];
        if (welch(x, o).power != ref[idx]) bad[static_cast<std::size_t>(k)] = 1;
      }
    });
  }
  for (auto& t : th) t.join();
  for (int b : bad) EXPECT_EQ(b, 0);
}

TEST(Welch, WindowsMatchScipyDefinitions) {
  const auto h = make_window(Window::hann, 8);
  EXPECT_NEAR(h[0], 0.0, 1e-15);
  EXPECT_NEAR(h[4], 1.0, 1e-15);
  EXPECT_NEAR(h[2], 0.5, 1e-15);
  const auto b = make_window(Window::blackman, 1);
  EXPECT_EQ(b, std::vector<double>{1.0});
}
