// rpc_broadcast: what RpcServer::broadcast() costs the caller (the sweep thread) and how many
// notifications reach S WebSocket subscribers when M are pushed back to back. In-process server
// on 127.0.0.1 (ephemeral port); every wait is bounded.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "rheovane/daemon/rpc_server.hpp"
#include "ws_client.hpp"

namespace {

using json = rheovane::jsonrpc::json;
using clock_type = std::chrono::steady_clock;
using namespace std::chrono_literals;

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const auto index = static_cast<std::size_t>(p / 100.0 * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(index, sorted.size() - 1)];
}

}  // namespace

int main(int argc, char** argv) {
  int subscribers = 4;
  int messages = 20000;
  int bytes = 200;
  std::size_t queue_limit = 64;
  CLI::App app{"rpc_broadcast: cost of RpcServer::broadcast() and delivery to WebSocket subscribers"};
  app.add_option("--subscribers", subscribers, "WebSocket clients, each reading on its own thread")->check(CLI::Range(0, 64));
  app.add_option("--messages", messages, "notifications to broadcast")->check(CLI::Range(1, 1'000'000));
  app.add_option("--bytes", bytes, "payload size of each notification")->check(CLI::Range(0, 1 << 20));
  app.add_option("--queue-limit", queue_limit, "ServerOptions::queue_limit")->check(CLI::Range(1, 100000));
  CLI11_PARSE(app, argc, argv);

  rheovane::jsonrpc::Dispatcher dispatcher("rpc_broadcast", "1");
  rheovane::daemon::ServerOptions options;
  options.port = 0;
  options.queue_limit = queue_limit;
  rheovane::daemon::RpcServer server(dispatcher, options);
  server.start();
  const auto url = "http://127.0.0.1:" + std::to_string(server.port());

  std::vector<std::unique_ptr<rheovane::cli::WsClient>> clients;
  for (int i = 0; i < subscribers; ++i) clients.push_back(std::make_unique<rheovane::cli::WsClient>(url, 5s));
  std::vector<long long> received(static_cast<std::size_t>(subscribers), 0);
  std::atomic<bool> sending_done{false};
  std::vector<std::thread> readers;
  for (int i = 0; i < subscribers; ++i) {
    readers.emplace_back([&, i] {
      auto& client = *clients[static_cast<std::size_t>(i)];
      // Read until the sender is done and nothing more arrives for 300 ms.
      for (;;) {
        try {
          if (client.read_text(300ms)) {
            ++received[static_cast<std::size_t>(i)];
          } else if (sending_done) {
            return;
          }
        } catch (const std::exception&) {
          return;
        }
      }
    });
  }

  const auto notification =
      rheovane::jsonrpc::make_notification("sweep.progress", json{{"pad", std::string(static_cast<std::size_t>(bytes), 'p')}});
  std::vector<double> call_us;
  call_us.reserve(static_cast<std::size_t>(messages));
  const auto start = clock_type::now();
  for (int m = 0; m < messages; ++m) {
    const auto t0 = clock_type::now();
    server.broadcast(notification);
    call_us.push_back(std::chrono::duration<double, std::micro>(clock_type::now() - t0).count());
  }
  const double send_s = std::chrono::duration<double>(clock_type::now() - start).count();
  sending_done = true;
  for (auto& r : readers) r.join();

  std::sort(call_us.begin(), call_us.end());
  long long delivered = 0;
  for (auto n : received) delivered += n;
  std::printf("rpc_broadcast: subscribers=%d messages=%d bytes=%d queue_limit=%zu\n", subscribers, messages, bytes,
              queue_limit);
  std::printf("broadcast() call us: p50 %.1f  p99 %.1f  max %.1f  (%.0f calls/s)\n", percentile(call_us, 50),
              percentile(call_us, 99), call_us.back(), messages / send_s);
  std::printf("delivered %lld of %lld (%.1f %%), dropped %zu\n", delivered,
              static_cast<long long>(messages) * subscribers,
              subscribers == 0 ? 100.0 : 100.0 * static_cast<double>(delivered) / (static_cast<double>(messages) * subscribers),
              server.dropped_messages());
  clients.clear();
  server.stop();
  return 0;
}
