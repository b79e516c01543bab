// Interlock reaction time: a fault injected into the surrogate rig mid-point (a motor current that
// jumps above [limits] max_motor_current_a, or a generator running away from its setpoint) until
// the shaker's output is off, measured on the wall clock, over N trials per interlock. The rig runs
// in real time (pace = 1), the supervisor at its default 50 Hz with readbacks at 20 Hz.
// Usage: rheovane_interlock_reaction [TRIALS]   (prints a markdown table for docs/PERFORMANCE.md)
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/surrogate_faults.hpp"

using namespace rheovane;
using namespace rheovane::daemon;
using clk = std::chrono::steady_clock;

namespace {

bool shaker_on(hal::Rig& rig) {
  hal::ShakerReadback r;
  rig.shaker().readback(r);
  return r.output_on;
}

template <class P>
bool wait_until(P&& done, std::chrono::milliseconds timeout) {
  const auto until = clk::now() + timeout;
  while (clk::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return false;
}

// One trial: a long point driving the shaker, then the fault; returns ms until the shaker is off.
double trial(hal::Rig& rig, SweepEngine& engine, Supervisor& sup, bool drift) {
  SweepPlan plan;
  plan.amplitude_m = 0.026e-3;
  plan.frequencies_hz = {100.0};
  plan.settle_s = 0.2;
  plan.dwell_s = 30.0;
  sup.start_sweep(plan, {"bench", "in-process", "bench"});
  if (!wait_until([&] { return sup.state() == RigState::running && shaker_on(rig); }, std::chrono::seconds(10))) {
    std::fprintf(stderr, "the sweep did not start driving the shaker\n");
    std::exit(1);
  }
  // A random phase against the supervisor's period.
  std::this_thread::sleep_for(std::chrono::microseconds(100000 + std::rand() % 50000));
  sim::SurrogateFaults f;
  if (drift) {
    f.generator_drift_from_s = rig.clock().now_s();
    f.generator_drift_hz_per_s = 1000.0;  // 2 % of 100 Hz within 2 ms
  } else {
    f.current_climb_from_s = 0.0;
    f.current_climb_a_per_s = 1e6;  // above the limit at once
  }
  const auto t0 = clk::now();
  sim::set_surrogate_faults(rig, f);
  wait_until([&] { return !shaker_on(rig); }, std::chrono::seconds(5));
  const double ms = std::chrono::duration<double, std::milli>(clk::now() - t0).count();
  engine.join();
  sim::set_surrogate_faults(rig, {});
  wait_until([&] { return !engine.running(); }, std::chrono::seconds(5));
  sup.reset("bench");
  return ms;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 100;
  spdlog::set_level(spdlog::level::warn);  // the trips' log lines would bury the table
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-bench-interlock-" + std::to_string(::getpid()));
  auto rig = sim::make_virtual_rig(sim::parse_scene("[scene]\nmodel='surrogate'\npace=1.0\n", "bench"));
  RunStore store(dir);
  SweepEngine engine(*rig, store, "bench", [](const std::string&, const json&) {});
  Supervisor sup(*rig, engine, {}, {});
  sup.start();
  std::printf("| interlock | trials | p50 (ms) | p99 (ms) | max (ms) |\n|---|---:|---:|---:|---:|\n");
  for (bool drift : {false, true}) {
    std::vector<double> ms;
    for (int i = 0; i < trials; ++i) ms.push_back(trial(*rig, engine, sup, drift));
    std::printf("| %s | %d | %.1f | %.1f | %.1f |\n", drift ? "generator_setpoint (drift)" : "motor_current (jump)",
                trials, percentile(ms, 0.5), percentile(ms, 0.99), *std::max_element(ms.begin(), ms.end()));
    std::fflush(stdout);
  }
  sup.stop();
  std::filesystem::remove_all(dir);
  return 0;
}
