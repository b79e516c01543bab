// What thread synchronisation costs on this machine, the floor under the DEM's 2-thread step: the
// round trip of one cache line between two threads, libgomp's barrier, and the step's SpinBarrier.
// Usage: dem_sync_latency [rounds]   (figures: docs/performance/dem.md, "Two threads")
#include <omp.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "rheovane/dem/spin_barrier.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double line_round_trip_ns(int rounds) {
  alignas(64) static std::atomic<int> token{0};
  token = 0;
  std::thread echo([rounds] {
    for (int i = 0; i < rounds; ++i) {
      while (token.load(std::memory_order_acquire) != 2 * i + 1) {
      }
      token.store(2 * i + 2, std::memory_order_release);
    }
  });
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < rounds; ++i) {
    token.store(2 * i + 1, std::memory_order_release);
    while (token.load(std::memory_order_acquire) != 2 * i + 2) {
    }
  }
  const double s = seconds_since(t0);
  echo.join();
  return s / rounds * 1e9;
}

double omp_barrier_us(int rounds) {
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(2)
  {
    for (int i = 0; i < rounds; ++i) {
#pragma omp barrier
    }
  }
  return seconds_since(t0) / rounds * 1e6;
}

double spin_barrier_us(int rounds) {
  rheovane::dem::SpinBarrier barrier(2);
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(2)
  {
    for (int i = 0; i < rounds; ++i) barrier.arrive_and_wait();
  }
  return seconds_since(t0) / rounds * 1e6;
}

}  // namespace

int main(int argc, char** argv) {
  const int rounds = argc > 1 ? std::atoi(argv[1]) : 100000;
  std::printf("| probe | cost |\n|---|---|\n");
  std::printf("| cache-line round trip between 2 threads | %.0f ns |\n", line_round_trip_ns(rounds));
  std::printf("| libgomp barrier, 2 threads (OMP_WAIT_POLICY=%s) | %.2f us |\n",
              std::getenv("OMP_WAIT_POLICY") ? std::getenv("OMP_WAIT_POLICY") : "default", omp_barrier_us(rounds));
  std::printf("| rheovane::dem::SpinBarrier, 2 threads | %.2f us |\n", spin_barrier_us(rounds));
  return 0;
}
