// Speed of the analysis layer: batch and streaming omega and Welch.
//   build/<preset>/bench/analysis/rheovane_bench_analysis
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/streaming.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

using namespace rheovane::analysis;

namespace {

std::vector<double> noise(std::size_t n, unsigned seed = 1) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(n);
  for (auto& v : x) v = g(rng);
  return x;
}

Series theta(std::size_t n) {
  Series s;
  const auto e = noise(n);
  s.t.resize(n);
  s.v.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.t[i] = static_cast<double>(i) * 1e-3;
    s.v[i] = 3.0 * s.t[i] + 1e-3 * e[i];
  }
  return s;
}

void BM_Welch(benchmark::State& st) {
  const auto x = noise(static_cast<std::size_t>(st.range(0)));
  WelchOptions o;
  o.fs = 1000;
  o.nperseg = static_cast<std::size_t>(st.range(1));
  for (auto _ : st) benchmark::DoNotOptimize(welch(x, o));
  st.SetItemsProcessed(st.iterations() * st.range(0));
}
BENCHMARK(BM_Welch)->ArgsProduct({{1 << 12, 1 << 16, 1 << 20, 1 << 24}, {256, 4096}})->Unit(benchmark::kMicrosecond);

void BM_EstimateOmega(benchmark::State& st) {
  const auto s = theta(static_cast<std::size_t>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(estimate_omega(s));
  st.SetItemsProcessed(st.iterations() * st.range(0));
}
BENCHMARK(BM_EstimateOmega)->Arg(1 << 12)->Arg(1 << 16)->Arg(1 << 20)->Unit(benchmark::kMicrosecond);

void BM_StreamingOmegaAdd(benchmark::State& st) {
  const auto s = theta(1 << 20);
  for (auto _ : st) {
    StreamingOmega so({}, 4096);
    for (std::size_t i = 0; i < s.size(); ++i) so.add(s.t[i], s.v[i]);
    benchmark::DoNotOptimize(so.estimate());
  }
  st.SetItemsProcessed(st.iterations() * (1 << 20));
}
BENCHMARK(BM_StreamingOmegaAdd)->Unit(benchmark::kMillisecond);

void BM_StreamingOmegaEstimate(benchmark::State& st) {
  const auto s = theta(1 << 20);
  StreamingOmega so({}, 4096);
  for (std::size_t i = 0; i < s.size(); ++i) so.add(s.t[i], s.v[i]);
  for (auto _ : st) benchmark::DoNotOptimize(so.estimate());
}
BENCHMARK(BM_StreamingOmegaEstimate)->Unit(benchmark::kMicrosecond);

void BM_StreamingWelchAdd(benchmark::State& st) {
  const auto x = noise(1 << 20);
  WelchOptions o;
  o.nperseg = static_cast<std::size_t>(st.range(0));
  for (auto _ : st) {
    StreamingWelch sw(o);
    for (double v : x) sw.add(v);
    benchmark::DoNotOptimize(sw.spectrum());
  }
  st.SetItemsProcessed(st.iterations() * (1 << 20));
}
BENCHMARK(BM_StreamingWelchAdd)->Arg(256)->Arg(4096)->Unit(benchmark::kMillisecond);

void BM_DetectTransitions(benchmark::State& st) {
  std::vector<SweepPoint> pts;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.02);
  for (int rep = 0; rep < 3; ++rep)
    for (int i = 0; i < 60; ++i) {
      const double f = 10.0 + i;
      pts.push_back({f, (f > 25 ? 1 - std::exp(-(f / 25 - 1) / 0.15) : 0.0) + g(rng), 0.02});
    }
  for (auto _ : st) benchmark::DoNotOptimize(detect_transitions(pts));
}
BENCHMARK(BM_DetectTransitions)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
