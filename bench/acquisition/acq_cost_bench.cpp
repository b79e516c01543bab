// acq_cost_bench: what the acquisition loop costs and how fast an abort ends a run, on the
// surrogate rig behind a real SweepEngine (readers, storage, analysis, publisher, the sweep).
//   acq_cost_bench idle [--seconds 10]
//     process CPU (getrusage) while no sweep runs, as % of one core
//   acq_cost_bench sweep [--points 4 --settle 0.5 --dwell 1.5] [--pace 1]
//     process CPU during a surrogate sweep, as % of one core and per second of rig time
//   acq_cost_bench abort [--trials 50] [--load-threads 2]
//     a paced (pace = 1) sweep aborted at spread moments while busy threads load the CPU:
//     abort -> run finished latency, p50/p99/max, and how many ended 'aborted'
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"

namespace {

using namespace rheovane;
using Wall = std::chrono::steady_clock;

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::unique_ptr<hal::Rig> surrogate(double pace) {
  return sim::make_virtual_rig(
      sim::parse_scene("[scene]\nmodel='surrogate'\nseed=3\npace=" + std::to_string(pace) + "\n", "bench.toml"));
}

struct Bench {
  std::filesystem::path dir;
  std::unique_ptr<hal::Rig> rig;
  std::unique_ptr<daemon::RunStore> store;
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  Wall::time_point finished_at;
  std::string state;
  std::unique_ptr<daemon::SweepEngine> engine;

  explicit Bench(double pace)
      : dir(std::filesystem::temp_directory_path() / ("acq-cost-bench-" + std::to_string(::getpid()))),
        rig(surrogate(pace)) {
    std::filesystem::remove_all(dir);
    store = std::make_unique<daemon::RunStore>(dir);
    daemon::acq::LoopOptions o;
    o.settle.stationary_test = false;
    engine = std::make_unique<daemon::SweepEngine>(*rig, *store, "bench",
                                                   [this](const std::string& method, const daemon::json& p) {
                                                     if (method != "sweep.finished") return;
                                                     std::lock_guard lock(m);
                                                     finished = true;
                                                     finished_at = Wall::now();
                                                     state = p["state"].get<std::string>();
                                                     cv.notify_all();
                                                   },
                                                   o);
  }
  ~Bench() {
    engine.reset();
    std::filesystem::remove_all(dir);
  }
  void start(const daemon::SweepPlan& plan) {
    {
      std::lock_guard lock(m);
      finished = false;
    }
    if (!engine->start(plan, {"bench", "in-process"})) throw std::runtime_error("a sweep is already running");
  }
  void wait_finished() {
    std::unique_lock lock(m);
    cv.wait_for(lock, std::chrono::seconds(120), [&] { return finished; });
    engine->join();
  }
};

daemon::SweepPlan plan_of(int points, double settle, double dwell) {
  daemon::SweepPlan p;
  p.amplitude_m = 0.026e-3;
  for (int i = 0; i < points; ++i) p.frequencies_hz.push_back(60.0 + 60.0 * i);
  p.settle_s = settle;
  p.dwell_s = dwell;
  return p;
}

int idle(double seconds) {
  for (double pace : {0.0, 1.0}) {
    Bench b(pace);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // threads started and backed off
    const double c0 = cpu_seconds();
    const auto w0 = Wall::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    const double cpu = cpu_seconds() - c0, wall = std::chrono::duration<double>(Wall::now() - w0).count();
    std::printf("| idle, surrogate pace = %.0f | %.1f s | %.3f s | %.2f %% |\n", pace, wall, cpu, 100.0 * cpu / wall);
  }
  return 0;
}

int sweep(int points, double settle, double dwell, double pace) {
  Bench b(pace);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double c0 = cpu_seconds();
  const auto w0 = Wall::now();
  b.start(plan_of(points, settle, dwell));
  b.wait_finished();
  const double cpu = cpu_seconds() - c0, wall = std::chrono::duration<double>(Wall::now() - w0).count();
  const double rig_s = points * (settle + dwell);
  std::printf("| sweep, surrogate pace = %.0f, %d points x (%.1f s + %.1f s) | %.2f s | %.3f s | %.1f %% | %.3f s per rig s |\n",
              pace, points, settle, dwell, wall, cpu, 100.0 * cpu / wall, cpu / rig_s);
  return b.state == "complete" ? 0 : 1;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

int abort_latency(int trials, unsigned load_threads) {
  Bench b(1.0);
  std::atomic<bool> stop{false};
  std::vector<std::thread> load;
  for (unsigned i = 0; i < load_threads; ++i) {
    load.emplace_back([&] {
      volatile double x = 1.0;
      while (!stop.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
    });
  }
  std::vector<double> ms;
  int aborted = 0;
  for (int k = 0; k < trials; ++k) {
    b.start(plan_of(4, 0.25, 0.35));
    std::this_thread::sleep_for(std::chrono::duration<double>(1.5 * (k + 0.5) / trials));
    const auto asked = Wall::now();
    b.engine->abort();
    b.wait_finished();
    ms.push_back(1e3 * std::chrono::duration<double>(b.finished_at - asked).count());
    aborted += b.state == "aborted" ? 1 : 0;
  }
  stop = true;
  for (auto& t : load) t.join();
  std::printf("| abort -> run finished, pace = 1, %u load threads | %d | %d | %.1f | %.1f | %.1f |\n", load_threads,
              trials, aborted, percentile(ms, 0.5), percentile(ms, 0.99), percentile(ms, 1.0));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"acq_cost_bench: the acquisition loop's CPU cost and abort latency on the surrogate rig"};
  app.require_subcommand(1);
  spdlog::set_level(spdlog::level::warn);
  double seconds = 10.0, settle = 0.5, dwell = 1.5, pace = 1.0;
  int points = 4, trials = 50;
  unsigned load_threads = 2;
  auto* i = app.add_subcommand("idle", "CPU while no sweep runs");
  i->add_option("--seconds", seconds)->check(CLI::Range(1.0, 600.0));
  auto* s = app.add_subcommand("sweep", "CPU during a surrogate sweep");
  s->add_option("--points", points)->check(CLI::Range(1, 100));
  s->add_option("--settle", settle)->check(CLI::Range(0.0, 60.0));
  s->add_option("--dwell", dwell)->check(CLI::Range(0.1, 60.0));
  s->add_option("--pace", pace)->check(CLI::Range(0.0, 100.0));
  auto* a = app.add_subcommand("abort", "abort latency under CPU load");
  a->add_option("--trials", trials)->check(CLI::Range(1, 1000));
  a->add_option("--load-threads", load_threads)->check(CLI::Range(0u, 64u));
  CLI11_PARSE(app, argc, argv);
  if (i->parsed()) return idle(seconds);
  if (s->parsed()) return sweep(points, settle, dwell, pace);
  return abort_latency(trials, load_threads);
}
