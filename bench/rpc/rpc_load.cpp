// rpc_load: sends JSON-RPC requests over kept-alive HTTP connections for a bounded time and
// reports throughput and latency percentiles. Without --url it serves itself: an in-process
// RpcServer on 127.0.0.1 with an ephemeral port and a trivial "echo" method, so the figure is
// the transport's cost (Beast + dispatcher + client), not any handler's.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <optional>
#include <thread>
#include <vector>

#include "rheovane/daemon/rpc_server.hpp"
#include "rpc_client.hpp"

namespace {

using json = rheovane::jsonrpc::json;
using clock_type = std::chrono::steady_clock;

struct Settings {
  std::string url;               // empty: start an in-process server
  std::string method = "echo";
  std::string params = R"({"amplitude_mm":0.1,"frequency_hz":50})";
  int connections = 1;
  double seconds = 3.0;
  long long max_requests = 1'000'000;
  int server_threads = 1;
};

struct WorkerResult {
  std::vector<double> latencies_us;
  long long errors = 0;
  std::string first_error;
};

WorkerResult run_worker(const Settings& s, const json& params, clock_type::time_point stop_at,
                        std::atomic<long long>& budget) {
  WorkerResult result;
  result.latencies_us.reserve(1 << 16);
  rheovane::cli::RpcClient client(s.url, std::chrono::milliseconds(2000));
  while (clock_type::now() < stop_at && budget.fetch_sub(1) > 0) {
    const auto start = clock_type::now();
    try {
      (void)client.call(s.method, params);
      result.latencies_us.push_back(std::chrono::duration<double, std::micro>(clock_type::now() - start).count());
    } catch (const std::exception& e) {
      if (result.errors++ == 0) result.first_error = e.what();
    }
  }
  return result;
}

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const auto index = static_cast<std::size_t>(p / 100.0 * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(index, sorted.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  Settings s;
  CLI::App app{"rpc_load: JSON-RPC over kept-alive HTTP, bounded in time and count"};
  app.add_option("--url", s.url, "daemon to load, e.g. http://127.0.0.1:7410 (default: an in-process echo server)");
  app.add_option("--method", s.method, "method to call");
  app.add_option("--params", s.params, "params, as JSON");
  app.add_option("--connections", s.connections, "concurrent clients, one connection each")->check(CLI::Range(1, 64));
  app.add_option("--seconds", s.seconds, "how long to run")->check(CLI::Range(0.1, 60.0));
  app.add_option("--requests", s.max_requests, "stop after this many requests in total")->check(CLI::Range(1LL, 100'000'000LL));
  app.add_option("--server-threads", s.server_threads, "I/O threads of the in-process server")->check(CLI::Range(1, 16));
  CLI11_PARSE(app, argc, argv);

  const auto params = json::parse(s.params, nullptr, false);
  if (params.is_discarded()) {
    std::fprintf(stderr, "rpc_load: --params is not valid JSON: %s\n", s.params.c_str());
    return 2;
  }

  rheovane::jsonrpc::Dispatcher dispatcher("rpc_load", "1");
  dispatcher.add("echo", [](const json& p, const rheovane::jsonrpc::CallContext&) { return p; });
  std::optional<rheovane::daemon::RpcServer> server;
  if (s.url.empty()) {
    rheovane::daemon::ServerOptions options;
    options.port = 0;
    options.threads = s.server_threads;
    options.rate_per_s = 1e9;  // the transport's throughput, not the per-connection rate limit
    options.rate_burst = 1e9;
    server.emplace(dispatcher, options);
    server->start();
    s.url = "http://127.0.0.1:" + std::to_string(server->port());
  }

  std::atomic<long long> budget{s.max_requests};
  const auto start = clock_type::now();
  const auto stop_at = start + std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(s.seconds));
  std::vector<WorkerResult> results(static_cast<std::size_t>(s.connections));
  std::vector<std::thread> workers;
  for (int i = 0; i < s.connections; ++i) {
    workers.emplace_back([&, i] { results[static_cast<std::size_t>(i)] = run_worker(s, params, stop_at, budget); });
  }
  for (auto& w : workers) w.join();
  const double elapsed = std::chrono::duration<double>(clock_type::now() - start).count();

  std::vector<double> all;
  long long errors = 0;
  std::string first_error;
  for (auto& r : results) {
    all.insert(all.end(), r.latencies_us.begin(), r.latencies_us.end());
    errors += r.errors;
    if (first_error.empty()) first_error = r.first_error;
  }
  std::sort(all.begin(), all.end());
  std::printf("rpc_load: %s method=%s connections=%d server_threads=%s\n", s.url.c_str(), s.method.c_str(), s.connections,
              server ? std::to_string(s.server_threads).c_str() : "(external)");
  std::printf("requests %zu  errors %lld  elapsed %.2f s  throughput %.0f req/s\n", all.size(), errors, elapsed,
              static_cast<double>(all.size()) / elapsed);
  std::printf("latency us: p50 %.1f  p90 %.1f  p99 %.1f  max %.1f\n", percentile(all, 50), percentile(all, 90),
              percentile(all, 99), all.empty() ? 0.0 : all.back());
  if (errors > 0) std::printf("first error: %s\n", first_error.c_str());
  if (server) server->stop();
  return errors > 0 ? 1 : 0;
}
