// acq_bench: measures the acquisition loop with synthetic sources on the monotonic clock.
//   acq_bench throughput [--rates 250000,1000000,...] [--seconds 2]
//     each rate split 1:4 between theta and Delta Z; a source holds what the reader has not
//     taken yet in a driver-sized buffer (65536 samples) and counts what overflows it: those
//     are the drops. The loop itself never drops for storage or analysis (it waits instead).
//   acq_bench latency [--theta-rate 1000 --dz-rate 1500] [--seconds 5] [--load PATH/rpc_load]
//     sample-to-storage (storage thread has the sample) and sample-to-subscriber (a live.omega
//     notification holding it reaches a WebSocket client) latency, p50/p99/max; with --load,
//     rpc_load runs in another process against the same server for the whole measurement.
#include <CLI/CLI.hpp>
#include <fcntl.h>
#include <spawn.h>
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/daemon/live_api.hpp"
#include "rheovane/daemon/live_hub.hpp"
#include "rheovane/daemon/rpc_server.hpp"
#include "ws_client.hpp"

extern char** environ;

namespace {

using namespace rheovane;
namespace acq = rheovane::daemon::acq;
using steady = std::chrono::steady_clock;

// The monotonic clock with an origin every thread of the bench shares.
// restart() moves the origin to now, so that setting the loop up (allocating and locking its
// rings) does not count as time the sources were producing.
class BenchClock final : public hal::Clock {
 public:
  BenchClock() = default;
  void restart() { origin_ = steady::now().time_since_epoch().count(); }
  // Negative until restart(): the sources produce nothing before it.
  double now_s() const override {
    if (origin_.load() == 0) return -1.0;
    return std::chrono::duration<double>(steady::now() - origin()).count();
  }
  void wait_until(double t) override {
    std::this_thread::sleep_until(origin() + std::chrono::duration_cast<steady::duration>(std::chrono::duration<double>(t)));
  }
  bool is_simulated() const override { return false; }

 private:
  steady::time_point origin() const { return steady::time_point(steady::duration(origin_.load())); }
  std::atomic<steady::rep> origin_{0};
};

// Sample k is due (has "arrived at the driver") at (k + 1) / rate: its stamp is device time
// from the sample index and the scan rate, as the laser's protocol gives it.
class Synthetic final : public hal::DisplacementSensor {
 public:
  Synthetic(const hal::Clock& clock, double rate, bool angle) : clock_(clock), rate_(rate), angle_(angle) {}
  std::string name() const override { return angle_ ? "synthetic theta" : "synthetic dz"; }
  std::string endpoint() const override { return "bench://"; }
  hal::Outcome init() override { return {}; }
  hal::Outcome safe_off() override { return {}; }
  double nominal_rate_hz() const override { return rate_; }
  double resolution_m() const override { return 1e-9; }
  hal::ReadResult read(std::span<hal::Sample> out) override {
    const double now = clock_.now_s();
    if (!(now > 0.0)) return {};  // before the origin (restart): nothing is due yet
    const auto due_total = static_cast<std::uint64_t>(std::floor(now * rate_));
    std::uint64_t due = due_total > produced_ ? due_total - produced_ : 0;
    if (due > buffer_) {  // the driver's buffer overflowed: those samples are lost
      overflow_.fetch_add(due - buffer_, std::memory_order_relaxed);
      produced_ += due - buffer_;
      due = buffer_;
    }
    const std::size_t n = std::min<std::uint64_t>(due, out.size());
    for (std::size_t i = 0; i < n; ++i) {
      const double t = static_cast<double>(produced_ + i + 1) / rate_;
      out[i] = {t, angle_ ? 3.0 * t : 1e-4 * std::sin(2 * M_PI * 50.0 * t), true};
    }
    produced_ += n;
    generated_.store(produced_, std::memory_order_relaxed);
    hal::ReadResult r;
    r.count = static_cast<std::uint32_t>(n);
    r.more = due > n;
    return r;
  }
  std::uint64_t overflow() const { return overflow_.load(); }
  std::uint64_t generated() const { return generated_.load(); }

 private:
  const hal::Clock& clock_;
  double rate_;
  bool angle_;
  std::uint64_t buffer_ = 65536, produced_ = 0;
  std::atomic<std::uint64_t> overflow_{0}, generated_{0};
};

class CountingSink final : public acq::PointSink {
 public:
  void write_point(acq::PointRecord&& p) override {
    for (const analysis::Series& s : p.samples) stored += s.size();
  }
  std::atomic<std::uint64_t> stored{0};
};

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0;
  std::size_t n = 0;
};
Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.n = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  p.p50 = v[v.size() / 2];
  p.p99 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
  p.max = v.back();
  return p;
}

// Points of `window_s` back to back for `seconds`, as SweepEngine runs them with no settle and
// no early end (the horizon is set to the window's end when it opens).
std::size_t drive_points(acq::AcquisitionLoop& loop, hal::Clock& clock, double seconds, double window_s) {
  const double stop = clock.now_s() + seconds;
  int i = 0;
  while (clock.now_s() < stop) {
    const double t = clock.now_s();
    loop.begin_point(i, 50.0, t);
    loop.open_window(i, t);
    loop.set_horizon(t + window_s);
    clock.wait_until(t + window_s);
    const double t1 = clock.now_s();
    loop.close_window(i, t1);
    loop.set_horizon(t1);
    loop.store_point(i, loop.wait_point(i, std::chrono::seconds(10)));
    ++i;
  }
  return static_cast<std::size_t>(i);
}

int throughput(const std::vector<double>& rates, double seconds) {
  std::printf("| offered (samples/s) | taken (samples/s) | stored | source overflow (drops) | reader waits | late samples |\n");
  std::printf("|---:|---:|---:|---:|---:|---:|\n");
  for (double rate : rates) {
    BenchClock clock;
    Synthetic theta(clock, rate / 5.0, true), dz(clock, rate * 4.0 / 5.0, false);
    acq::LoopOptions o;
    o.storage_ring_samples = std::size_t{1} << 20;
    o.analysis_ring_samples = std::size_t{1} << 18;
    acq::AcquisitionLoop loop(clock, theta, dz, o);
    CountingSink sink;
    loop.start();
    loop.begin_run(&sink, 1024, o.settle);
    clock.restart();
    const std::size_t points = drive_points(loop, clock, seconds, 0.5);
    const bool complete = loop.end_run(points, std::chrono::seconds(60));
    const double elapsed = clock.now_s();
    const auto& ct = loop.counters(acq::StreamId::theta);
    const auto& cd = loop.counters(acq::StreamId::dz);
    const std::uint64_t taken = ct.read + cd.read;
    const std::uint64_t loop_drops = ct.late + cd.late;  // the loop never drops; late = after the window closed
    std::printf("| %.0f | %.0f | %llu%s | %llu | %llu | %llu |\n", rate, static_cast<double>(taken) / elapsed,
                static_cast<unsigned long long>(sink.stored.load()), complete ? "" : " (incomplete)",
                static_cast<unsigned long long>(theta.overflow() + dz.overflow()),
                static_cast<unsigned long long>(ct.backpressure_waits + cd.backpressure_waits),
                static_cast<unsigned long long>(loop_drops));
    std::fflush(stdout);
    loop.stop();
  }
  return 0;
}

int latency(double theta_rate, double dz_rate, double seconds, const std::string& load) {
  BenchClock clock;
  Synthetic theta(clock, theta_rate, true), dz(clock, dz_rate, false);
  std::mutex m;
  std::vector<double> storage_ms, live_ms;
  acq::LoopOptions o;
  o.live_interval_s = 0.01;
  o.storage_probe = [&](std::size_t, double t) {
    const double now = clock.now_s();
    std::lock_guard lock(m);
    storage_ms.push_back((now - t) * 1e3);
  };
  jsonrpc::Dispatcher dispatcher("acq_bench", "0");
  dispatcher.add("echo", [](const jsonrpc::json& p, const jsonrpc::CallContext&) { return p; });
  std::unique_ptr<daemon::RpcServer> server;
  daemon::LiveHub hub([&server](const std::string& peer, const jsonrpc::json& n) { return server && server->send_to(peer, n); });
  acq::AcquisitionLoop loop(clock, theta, dz, o, [&hub](acq::LiveFrame&& f) { hub.deliver(std::move(f)); });
  dispatcher.add("live.subscribe", [&hub](const jsonrpc::json& p, const jsonrpc::CallContext& c) {
    return hub.subscribe(c.peer, {"omega"}, p.value("rate_hz", 1000.0));
  });
  daemon::ServerOptions so;
  so.port = 0;
  server = std::make_unique<daemon::RpcServer>(dispatcher, so);
  server->start();
  const std::string url = "http://127.0.0.1:" + std::to_string(server->port());
  loop.start();
  CountingSink sink;
  loop.begin_run(&sink, 1024, o.settle);

  std::atomic<bool> stop{false};
  std::thread subscriber([&] {
    cli::WsClient ws(url, std::chrono::milliseconds(2000));
    ws.call("live.subscribe", {{"rate_hz", 1000.0}});
    while (!stop) {
      auto n = ws.read(std::chrono::milliseconds(100));
      if (!n || n->value("method", "") != "live.omega") continue;
      const double now = clock.now_s();
      std::lock_guard lock(m);
      live_ms.push_back((now - (*n)["params"]["t_s"].get<double>()) * 1e3);
    }
  });
  pid_t load_pid = -1;
  const std::string load_out = "/tmp/acq_bench_load_" + std::to_string(::getpid()) + ".txt";
  if (!load.empty()) {
    const std::string secs = std::to_string(seconds + 1.0);
    std::vector<std::string> args{load, "--url", url, "--connections", "2", "--seconds", secs};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, load_out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (posix_spawn(&load_pid, load.c_str(), &fa, nullptr, argv.data(), environ) != 0) load_pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // let the load ramp up first
  }
  clock.restart();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  {
    std::lock_guard lock(m);
    storage_ms.clear();
    live_ms.clear();
  }
  const std::size_t points = drive_points(loop, clock, seconds, 0.5);
  stop = true;
  subscriber.join();
  loop.end_run(points, std::chrono::seconds(30));
  std::string load_line = "none";
  if (load_pid > 0) {
    int status = 0;
    waitpid(load_pid, &status, 0);
    std::ifstream in(load_out);
    std::string line, all;
    while (std::getline(in, line)) all += line + " ";
    load_line = all;
    std::remove(load_out.c_str());
  }
  loop.stop();
  server->stop();
  const Percentiles s = percentiles(storage_ms), l = percentiles(live_ms);
  std::printf("theta %.0f Hz + dz %.0f Hz for %.1f s; RPC load: %s\n", theta_rate, dz_rate, seconds, load_line.c_str());
  std::printf("| path | n | p50 (ms) | p99 (ms) | max (ms) |\n|---|---:|---:|---:|---:|\n");
  std::printf("| sample -> storage thread | %zu | %.3f | %.3f | %.3f |\n", s.n, s.p50, s.p99, s.max);
  std::printf("| sample -> WebSocket subscriber (live.omega) | %zu | %.3f | %.3f | %.3f |\n", l.n, l.p50, l.p99, l.max);
  const auto& ct = loop.counters(acq::StreamId::theta);
  const auto& cd = loop.counters(acq::StreamId::dz);
  std::printf("source overflow %llu, late samples %llu, live frames dropped %llu\n",
              static_cast<unsigned long long>(theta.overflow() + dz.overflow()),
              static_cast<unsigned long long>(ct.late + cd.late),
              static_cast<unsigned long long>(loop.live_dropped()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"acq_bench: acquisition loop throughput and latency with synthetic sources"};
  app.require_subcommand(1);
  spdlog::set_level(spdlog::level::warn);
  std::vector<double> rates{250e3, 500e3, 1e6, 2e6, 4e6};
  double seconds = 2.0, theta_rate = 1000.0, dz_rate = 1500.0;
  std::string load;
  auto* t = app.add_subcommand("throughput", "rising rates until drops");
  t->add_option("--rates", rates, "aggregate offered rates, samples/s")->delimiter(',');
  t->add_option("--seconds", seconds, "per rate")->check(CLI::Range(0.5, 30.0));
  auto* l = app.add_subcommand("latency", "sample-to-storage and sample-to-subscriber latency");
  l->add_option("--theta-rate", theta_rate, "encoder rate, Hz");
  l->add_option("--dz-rate", dz_rate, "laser rate, Hz");
  l->add_option("--seconds", seconds, "measurement time")->check(CLI::Range(0.5, 60.0));
  l->add_option("--load", load, "path of rpc_load: run it against the server meanwhile (another process)");
  CLI11_PARSE(app, argc, argv);
  if (t->parsed()) return throughput(rates, seconds);
  return latency(theta_rate, dz_rate, seconds, load);
}
