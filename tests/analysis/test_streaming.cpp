#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "rheovane/analysis/streaming.hpp"

using namespace rheovane::analysis;

namespace {

Series noisy_theta(std::size_t n, double dt, double omega, double ar_rho, double sigma, unsigned seed,
                   double wrap = 0.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Series s;
  double ar = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = (static_cast<double>(i) + 0.3 * std::sin(static_cast<double>(i))) * dt;  // non-uniform, increasing
    ar = ar_rho * ar + sigma * g(rng);
    double v = 0.4 + omega * t + ar;
    if (wrap > 0) v = std::fmod(std::fmod(v, wrap) + wrap, wrap);
    s.t.push_back(t);
    s.v.push_back(v);
  }
  return s;
}

void expect_rel(double a, double b, double rel, const char* what) {
  EXPECT_LE(std::fabs(a - b), rel * std::max(std::fabs(a), std::fabs(b)) + 1e-300) << what << ": " << a << " vs " << b;
}

}  // namespace

TEST(StreamingOmega, EqualsBatch) {
  struct Case {
    std::size_t n, provisional;
    double rho;
    double wrap;
  } cases[] = {{100, 65536, 0.0, 0.0},   {5000, 256, 0.0, 0.0}, {100000, 1024, 0.9, 0.0},
               {300000, 65536, 0.99, 0.0}, {200000, 4096, 0.5, 2 * std::numbers::pi}, {12345, 64, 0.0, 0.0}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.n);
    OmegaOptions o;
    o.wrap_period_rad = c.wrap;
    Series s = noisy_theta(c.n, 1e-3, 7.0, c.rho, 0.01, static_cast<unsigned>(c.n), c.wrap);
    s.valid.assign(s.size(), 1);
    for (std::size_t i = 17; i < s.size(); i += 1001) s.valid[i] = 0;
    if (s.size() > 50) s.v[40] = std::nan("");
    const auto batch = estimate_omega(s, o);
    StreamingOmega st(o, c.provisional);
    st.add(s);
    const auto live = st.estimate();
    ASSERT_TRUE(batch.ok && live.ok);
    EXPECT_EQ(live.samples_used, batch.samples_used);
    expect_rel(live.omega_rad_s, batch.omega_rad_s, 1e-9, "omega");
    expect_rel(live.stderr_rad_s, batch.stderr_rad_s, 1e-9, "stderr");
    expect_rel(live.naive_stderr_rad_s, batch.naive_stderr_rad_s, 1e-9, "naive stderr");
    EXPECT_EQ(live.block_size, batch.block_size);
    EXPECT_EQ(live.stalled, batch.stalled);
    EXPECT_EQ(live.stderr_converged, batch.stderr_converged);
  }
}

TEST(StreamingOmega, EqualsBatchAtEveryPrefix) {
  Series s = noisy_theta(3000, 1e-3, -2.0, 0.7, 0.01, 1);
  StreamingOmega st({}, 128);
  for (std::size_t i = 0; i < s.size(); ++i) {
    st.add(s.t[i], s.v[i]);
    if (i % 97 != 0 && i + 1 != s.size()) continue;
    Series pre;
    pre.t.assign(s.t.begin(), s.t.begin() + static_cast<std::ptrdiff_t>(i + 1));
    pre.v.assign(s.v.begin(), s.v.begin() + static_cast<std::ptrdiff_t>(i + 1));
    const auto b = estimate_omega(pre), l = st.estimate();
    ASSERT_EQ(b.ok, l.ok) << i;
    if (!b.ok) continue;
    expect_rel(l.omega_rad_s, b.omega_rad_s, 1e-9, "omega");
    expect_rel(l.stderr_rad_s, b.stderr_rad_s, 1e-9, "stderr");
  }
}

TEST(StreamingOmega, RejectsOutOfOrderSamples) {
  StreamingOmega st;
  st.add(0.0, 0.0);
  st.add(1.0, 1.0);
  st.add(0.5, 7.0);
  st.add(2.0, 2.0);
  EXPECT_EQ(st.rejected(), 1u);
  EXPECT_EQ(st.size(), 3u);
  EXPECT_NEAR(st.estimate().omega_rad_s, 1.0, 1e-12);
  st.reset();
  EXPECT_EQ(st.size(), 0u);
  EXPECT_FALSE(st.estimate().ok);
}

TEST(StreamingWelch, EqualsBatch) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(50000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.05 * static_cast<double>(i)) + 0.1 * g(rng) + 2.0;
  struct Case {
    std::size_t nperseg;
    std::optional<std::size_t> noverlap;
    Window w;
    Detrend d;
    Scaling s;
  } cases[] = {{256, std::nullopt, Window::hann, Detrend::constant, Scaling::density},
               {1000, 999, Window::boxcar, Detrend::linear, Scaling::spectrum},
               {333, 0, Window::blackman, Detrend::none, Scaling::density},
               {4096, 1000, Window::hamming, Detrend::linear, Scaling::density}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.nperseg);
    WelchOptions o;
    o.fs = 123.0;
    o.nperseg = c.nperseg;
    o.noverlap = c.noverlap;
    o.window = c.w;
    o.detrend = c.d;
    o.scaling = c.s;
    StreamingWelch sw(o);
    sw.add(std::span<const double>(x).first(777));
    for (std::size_t i = 777; i < x.size(); ++i) sw.add(x[i]);
    const auto live = sw.spectrum();
    const auto batch = welch(x, o);
    ASSERT_EQ(live.segments, batch.segments);
    ASSERT_EQ(live.power.size(), batch.power.size());
    for (std::size_t k = 0; k < live.power.size(); ++k) expect_rel(live.power[k], batch.power[k], 1e-12, "power");
    EXPECT_EQ(live.frequency_hz, batch.frequency_hz);
  }
}

TEST(StreamingWelch, FlaggedSamplesAndShortInputMatchBatch) {
  std::vector<double> x(3000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::cos(0.2 * static_cast<double>(i));
  Series s;
  s.v = x;
  s.t.assign(x.size(), 0.0);
  s.valid.assign(x.size(), 1);
  s.valid[500] = 0;
  s.v[2000] = std::nan("");
  WelchOptions o;
  o.nperseg = 256;
  StreamingWelch sw(o);
  for (std::size_t i = 0; i < x.size(); ++i) sw.add(s.v[i], s.valid[i] != 0);
  const auto live = sw.spectrum(), batch = welch(s, o);
  ASSERT_EQ(live.segments, batch.segments);
  EXPECT_EQ(live.power, batch.power);
  // Fewer samples than nperseg: nperseg shrinks, as in the batch function.
  StreamingWelch few(o);
  few.add(std::span<const double>(x).first(100));
  const auto fb = welch(std::span<const double>(x).first(100), o);
  EXPECT_EQ(few.spectrum().power, fb.power);
  EXPECT_THROW(StreamingWelch(WelchOptions{.fs = 1.0, .nperseg = 8, .noverlap = 8}), std::invalid_argument);
}

TEST(StreamingOmega, GapsAndCopiesMatchBatch) {
  const double two_pi = 2.0 * std::numbers::pi;
  Series s = noisy_theta(20000, 1e-3, 40.0, 0.3, 0.001, 5, two_pi);
  s.valid.assign(s.size(), 1);
  for (std::size_t i = 5000; i < 5300; ++i) s.valid[i] = 0;  // 0.3 s hole: ~2 turns unseen
  OmegaOptions o;
  o.wrap_period_rad = two_pi;
  const auto batch = estimate_omega(s, o);
  EXPECT_NEAR(batch.omega_rad_s, 40.0, 1e-3);
  StreamingOmega st(o, 512);
  st.add(s);
  const StreamingOmega copy = st;  // copies carry the unwrapping state
  expect_rel(copy.estimate().omega_rad_s, batch.omega_rad_s, 1e-9, "omega");
  expect_rel(copy.estimate().stderr_rad_s, batch.stderr_rad_s, 1e-9, "stderr");
}
