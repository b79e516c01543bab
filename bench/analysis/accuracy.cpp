// Accuracy against cost for the analysis layer, as Markdown tables (docs/performance/analysis.md):
//   1. omega error against record length and sample rate (AR(1) angle noise), with the
//      reported (blocked) error, the textbook error, and the coverage of +-2 reported errors;
//   2. Welch spectrum variance against the number of segments;
//   3. f1 / f2 error against points per sweep and repeats (surrogate rise-and-fall curve).
//   build/<preset>/bench/analysis/rheovane_analysis_accuracy [--quick]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

using namespace rheovane::analysis;

namespace {

void omega_table(bool quick) {
  std::printf("### omega: error against record length and sample rate\n\n");
  std::printf("theta = omega t + AR(1) noise, stationary sigma = 1 mrad, correlation time 10 ms; "
              "omega = 3 rad/s. %s trials per cell.\n\n", quick ? "50" : "200");
  std::printf("| T (s) | fs (Hz) | samples | rms error (rad/s) | mean reported se | mean textbook se | "
              "coverage of +-2 se | time per estimate (ms) |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  const double tau = 0.01, sigma = 1e-3, omega = 3.0;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0.0, 1.0);
  for (double T : {0.5, 2.0, 8.0, 32.0}) {
    for (double fs : {100.0, 1000.0, 10000.0}) {
      const auto n = static_cast<std::size_t>(T * fs);
      if (quick && n > 100000) continue;
      const int trials = quick ? 50 : (n > 100000 ? 100 : 200);
      const double rho = std::exp(-1.0 / (fs * tau));
      const double innov = sigma * std::sqrt(1.0 - rho * rho);
      double se2 = 0, se = 0, naive = 0, secs = 0;
      int covered = 0;
      Series s;
      s.t.resize(n);
      s.v.resize(n);
      for (int k = 0; k < trials; ++k) {
        double ar = sigma * g(rng);
        for (std::size_t i = 0; i < n; ++i) {
          ar = rho * ar + innov * g(rng);
          s.t[i] = static_cast<double>(i) / fs;
          s.v[i] = omega * s.t[i] + ar;
        }
        const auto t0 = std::chrono::steady_clock::now();
        const auto e = estimate_omega(s);
        secs += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double err = e.omega_rad_s - omega;
        se2 += err * err;
        se += e.stderr_rad_s;
        naive += e.naive_stderr_rad_s;
        covered += std::fabs(err) < 2.0 * e.stderr_rad_s;
      }
      std::printf("| %.1f | %.0f | %zu | %.3e | %.3e | %.3e | %.2f | %.3f |\n", T, fs, n, std::sqrt(se2 / trials),
                  se / trials, naive / trials, static_cast<double>(covered) / trials, 1e3 * secs / trials);
    }
  }
  std::printf("\n");
}

void spectrum_table(bool quick) {
  std::printf("### Welch: spectrum variance against the number of segments\n\n");
  std::printf("Unit white noise, nperseg 256, Hann, 50%% overlap; relative standard deviation of the "
              "density over bins 5..120 and %s records.\n\n", quick ? "20" : "100");
  std::printf("| segments | samples | relative std of P | 1/sqrt(segments) |\n|---:|---:|---:|---:|\n");
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  WelchOptions o;
  o.nperseg = 256;
  const int trials = quick ? 20 : 100;
  for (std::size_t K : {1u, 3u, 7u, 15u, 31u, 63u, 127u, 255u}) {
    const std::size_t n = 128 * (K + 1);
    double s1 = 0, s2 = 0;
    std::size_t m = 0;
    std::vector<double> x(n);
    for (int k = 0; k < trials; ++k) {
      for (auto& v : x) v = g(rng);
      const auto sp = welch(x, o);
      for (std::size_t b = 5; b <= 120; ++b) {
        s1 += sp.power[b];
        s2 += sp.power[b] * sp.power[b];
        ++m;
      }
    }
    const double mean = s1 / static_cast<double>(m);
    const double sd = std::sqrt(s2 / static_cast<double>(m) - mean * mean);
    std::printf("| %zu | %zu | %.3f | %.3f |\n", K, n, sd / mean, 1.0 / std::sqrt(static_cast<double>(K)));
  }
  std::printf("\n");
}

double rise_fall(double f, double f1) {
  const double rise = f <= f1 ? 0.0 : 1.0 - std::exp(-(f / f1 - 1.0) / 0.15);
  return rise / (1.0 + std::exp((f / f1 - 2.5) / 0.12));
}

void transitions_table(bool quick) {
  const double f1 = 20.0, lo = 10.0, hi = 70.0;
  // The curve's true maximum and the frequency where it falls to half of it.
  double wmax = 0, fmax = 0;
  for (double f = lo; f <= hi; f += 1e-4)
    if (rise_fall(f, f1) > wmax) wmax = rise_fall(f, f1), fmax = f;
  double f2 = 0;
  for (double f = fmax; f <= hi; f += 1e-5)
    if (rise_fall(f, f1) < 0.5 * wmax) {
      f2 = f;
      break;
    }
  std::printf("### Transitions: f1 and f2 error against points per sweep and repeats\n\n");
  std::printf("omega(f) rises from 0 at f1 = %.1f Hz like 1 - exp(-(f/f1 - 1)/0.15) and falls past 2.5 f1 "
              "(true f2 at half maximum: %.3f Hz); sweep %.0f..%.0f Hz, noise 5%% of omega_max per repeat, "
              "stated errors 5%%; %s sweeps per cell. Errors are against the true f1 (onset), so the 10%% "
              "crossing's bias (+%.2f Hz) is included.\n\n",
              f1, f2, lo, hi, quick ? "50" : "200", f1 * 0.15 * std::log(1 / 0.9));
  std::printf("| points | repeats | f1 rms error (Hz) | mean reported f1 error | f2 rms error (Hz) | "
              "mean reported f2 error | f2 found |\n|---:|---:|---:|---:|---:|---:|---:|\n");
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 0.05 * wmax);
  const int trials = quick ? 50 : 200;
  for (int npts : {10, 20, 40, 80}) {
    for (int reps : {1, 3, 5}) {
      double e1 = 0, r1 = 0, e2 = 0, r2 = 0;
      int n1 = 0, n2 = 0;
      for (int k = 0; k < trials; ++k) {
        std::vector<SweepPoint> pts;
        for (int r = 0; r < reps; ++r)
          for (int i = 0; i < npts; ++i) {
            const double f = lo + (hi - lo) * i / (npts - 1);
            pts.push_back({f, rise_fall(f, f1) + g(rng), 0.05 * wmax});
          }
        const auto t = detect_transitions(pts);
        if (t.f1_hz) {
          e1 += (*t.f1_hz - f1) * (*t.f1_hz - f1);
          r1 += *t.f1_err_hz;
          ++n1;
        }
        if (t.f2_hz) {
          e2 += (*t.f2_hz - f2) * (*t.f2_hz - f2);
          r2 += *t.f2_err_hz;
          ++n2;
        }
      }
      std::printf("| %d | %d | %.3f | %.3f | %.3f | %.3f | %.2f |\n", npts, reps, std::sqrt(e1 / std::max(n1, 1)),
                  r1 / std::max(n1, 1), std::sqrt(e2 / std::max(n2, 1)), r2 / std::max(n2, 1),
                  static_cast<double>(n2) / trials);
    }
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  omega_table(quick);
  spectrum_table(quick);
  transitions_table(quick);
  return 0;
}
