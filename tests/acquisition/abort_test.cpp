// Abort always works, fast: a paced sweep (pace = 1, real time) aborted at 100 moments spread
// over its points (settling, dwell, the hand-over to storage after a window closes), under a CPU
// load this test creates, ends 'aborted' within 1 s every time, with every point that the sweep
// had reported done in the run file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "harness.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"

using namespace acqtest;
using rheovane::daemon::SweepEngine;
using Wall = std::chrono::steady_clock;

namespace {

// Busy threads at the test's own priority: the "loaded machine" of the report.
class CpuLoad {
 public:
  explicit CpuLoad(unsigned threads) {
    for (unsigned i = 0; i < threads; ++i) {
      workers_.emplace_back([this] {
        volatile double x = 1.0;
        while (!stop_.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
      });
    }
  }
  ~CpuLoad() {
    stop_ = true;
    for (auto& w : workers_) w.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::vector<std::thread> workers_;
};

// What the engine's notifications said: points reported done, and the finished run.
struct Watch {
  std::mutex m;
  std::condition_variable cv;
  std::size_t done = 0;
  bool finished = false;
  Wall::time_point finished_at;
  daemon::json run;

  void on(const std::string& method, const daemon::json& params) {
    std::lock_guard lock(m);
    if (method == "sweep.progress") done = params["done"].get<std::size_t>();
    if (method == "sweep.finished") {
      finished = true;
      finished_at = Wall::now();
      run = params;
    }
    cv.notify_all();
  }
  void reset() {
    std::lock_guard lock(m);
    done = 0;
    finished = false;
    run = nullptr;
  }
};

}  // namespace

TEST(Abort, APacedSweepAbortedAtAnyMomentEndsAbortedWithinOneSecondKeepingEveryPoint) {
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-acq-abort-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto rig = surrogate("pace = 1\n");
  daemon::RunStore store(dir);
  Watch watch;
  acq::LoopOptions o;
  o.settle.stationary_test = false;  // a fixed settle: the moments fall where they are meant to
  SweepEngine engine(*rig, store, "abort", [&](const std::string& m, const daemon::json& p) { watch.on(m, p); }, o);
  daemon::SweepPlan plan;
  plan.amplitude_m = 0.026e-3;
  plan.frequencies_hz = {60, 120, 180, 240};
  plan.settle_s = 0.25;
  plan.dwell_s = 0.35;
  // One point is ~0.6 s of rig time plus its close; the moments cover the first two and a half.
  constexpr int trials = 100;
  constexpr double span_s = 1.5;
  const CpuLoad load(std::max(2u, std::thread::hardware_concurrency()));
  int within = 0;
  double worst_s = 0.0;
  for (int k = 0; k < trials; ++k) {
    watch.reset();
    ASSERT_TRUE(engine.start(plan, {"t", "in-process"})) << "trial " << k;
    std::this_thread::sleep_for(std::chrono::duration<double>(span_s * (k + 0.5) / trials));
    std::size_t done_before = 0;
    {
      std::lock_guard lock(watch.m);
      done_before = watch.done;
    }
    const auto asked = Wall::now();
    const bool aborted = engine.abort();
    std::unique_lock lock(watch.m);
    ASSERT_TRUE(watch.cv.wait_for(lock, std::chrono::seconds(90), [&] { return watch.finished; })) << "trial " << k;
    const double latency = std::chrono::duration<double>(watch.finished_at - asked).count();
    worst_s = std::max(worst_s, latency);
    if (!aborted) continue;  // finished before the abort: nothing to measure (not counted)
    within += latency < 1.0 ? 1 : 0;
    EXPECT_LT(latency, 1.0) << "trial " << k << ": " << watch.run.dump();
    EXPECT_EQ(watch.run["state"], "aborted") << "trial " << k << ": " << watch.run.dump();
    const auto stored = store.load(watch.run["id"].get<std::string>());
    ASSERT_TRUE(stored) << "trial " << k << ": the run file is missing";
    const auto& points = (*stored)["points"];
    std::size_t ok = 0;
    for (const auto& p : points) ok += p["status"] == "ok" ? 1 : 0;
    EXPECT_GE(ok, done_before) << "trial " << k << ": a point reported done is not in the file";
    engine.join();
  }
  EXPECT_EQ(within, trials) << "worst abort latency " << worst_s << " s";
  std::filesystem::remove_all(dir);
}

// Timing-sensitive, so here (serial) rather than with the unit tests.
TEST(Pacing, ShortStallsAreCaughtUpSoASweepKeepsPaceOnAverage) {
  auto rig = surrogate("pace = 1\n");
  hal::Clock& clock = rig->clock();
  clock.wait_until(0.01);
  const auto t0 = Wall::now();
  for (double t = 0.05; t <= 0.6 + 1e-9; t += 0.05) {
    clock.wait_until(t);
    if (std::abs(t - 0.2) < 1e-9) std::this_thread::sleep_for(std::chrono::milliseconds(90));  // a short stall
  }
  const double wall = std::chrono::duration<double>(Wall::now() - t0).count();
  EXPECT_GE(wall, 0.58);
  EXPECT_LT(wall, 0.66) << "a 90 ms stall is caught up, not added (0.69 s)";
}
