// Times rheovane's welch() for the lengths given, printing CSV "n,nperseg,seconds": the C++ half
// of bench/analysis/psd_vs_scipy.py, which times scipy.signal.welch in the same run.
//   rheovane_psd_timing NPERSEG N1 [N2 ...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "rheovane/analysis/welch.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s NPERSEG N1 [N2 ...]\n", argv[0]);
    return 2;
  }
  const auto nperseg = static_cast<std::size_t>(std::strtoull(argv[1], nullptr, 10));
  std::printf("n,nperseg,seconds\n");
  for (int a = 2; a < argc; ++a) {
    const auto n = static_cast<std::size_t>(std::strtoull(argv[a], nullptr, 10));
    std::mt19937_64 rng(n);
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<double> x(n);
    for (auto& v : x) v = g(rng);
    rheovane::analysis::WelchOptions o;
    o.fs = 1000.0;
    o.nperseg = nperseg;
    // Best of several runs, each at least ~0.2 s, as timeit does on the Python side.
    double best = 1e300;
    (void)rheovane::analysis::welch(x, o);  // plan made once, outside the timing
    for (int rep = 0; rep < 5; ++rep) {
      int loops = 0;
      const auto t0 = std::chrono::steady_clock::now();
      double el = 0.0;
      do {
        volatile double sink = rheovane::analysis::welch(x, o).power[1];
        (void)sink;
        ++loops;
        el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      } while (el < 0.2);
      best = std::min(best, el / loops);
    }
    std::printf("%zu,%zu,%.6e\n", n, nperseg, best);
  }
  return 0;
}
