#pragma once
// A barrier for the step's few threads that spins (then yields) instead of sleeping. The step runs
// four barriers per ~20 us; libgomp's costs 1.5 us each on a 2-vCPU VM (8.8 us with passive waits),
// this one about 0.4 us (bench/dem, docs/performance/dem.md). Past kSpins polls it yields the core,
// so an oversubscribed machine still makes progress.
#include <atomic>
#include <thread>

namespace rheovane::dem {

class SpinBarrier {
 public:
  explicit SpinBarrier(int parties = 1) : parties_(parties) {}
  void reset(int parties) {
    parties_ = parties;
    count_.store(0, std::memory_order_relaxed);
  }

  void arrive_and_wait() {
    const unsigned gen = generation_.load(std::memory_order_acquire);
    if (count_.fetch_add(1, std::memory_order_acq_rel) + 1 == parties_) {
      count_.store(0, std::memory_order_relaxed);
      generation_.store(gen + 1, std::memory_order_release);
      return;
    }
    for (int spins = 0; generation_.load(std::memory_order_acquire) == gen; ++spins) {
      if (spins < kSpins) {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
      } else {
        std::this_thread::yield();
      }
    }
  }

 private:
  static constexpr int kSpins = 4000;
  int parties_;
  alignas(64) std::atomic<int> count_{0};
  alignas(64) std::atomic<unsigned> generation_{0};
};

}  // namespace rheovane::dem
