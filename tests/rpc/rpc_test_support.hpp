#pragma once
// Shared pieces of the RPC transport tests: a small dispatcher, a server on an ephemeral loopback
// port, and raw HTTP/WebSocket peers for what a well-behaved client would never send. Every wait
// here is bounded; the Beast code stays in rpc_test_support.cpp.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "rheovane/daemon/rpc_server.hpp"
#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::rpc_testing {

using json = jsonrpc::json;
using namespace std::chrono_literals;

// Methods: echo (returns params), who (the CallContext), busy (RpcError -32000 with data),
// add {a, b} (by-name numbers), blob {bytes, n} (a reply of `bytes` bytes, echoing n).
jsonrpc::Dispatcher make_dispatcher();

struct RawResponse {
  unsigned status = 0;  // 0: no response (connection closed or timed out)
  std::string content_type;
  std::string allow;
  std::string connection;
  std::string body;
};

// Sends one HTTP request on a fresh connection and reads one response, within `timeout`.
RawResponse http_request(std::uint16_t port, const std::string& method, const std::string& target,
                         const std::string& content_type, const std::string& body,
                         std::chrono::milliseconds timeout = 5s);

// Writes `bytes` verbatim on a fresh connection and reads one HTTP response, within `timeout`.
RawResponse raw_http(std::uint16_t port, const std::string& bytes, std::chrono::milliseconds timeout = 5s);

// Completes a WebSocket handshake on /ws and then never reads, with a small receive buffer, so
// the server's writes to it stall. Closes its socket on destruction.
class StalledWebSocket {
 public:
  explicit StalledWebSocket(std::uint16_t port);
  ~StalledWebSocket();
  StalledWebSocket(const StalledWebSocket&) = delete;
  StalledWebSocket& operator=(const StalledWebSocket&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A TCP listener (kernel backlog only) that accepts connections and never answers.
class SilentListener {
 public:
  SilentListener();
  ~SilentListener();
  SilentListener(const SilentListener&) = delete;
  SilentListener& operator=(const SilentListener&) = delete;
  [[nodiscard]] std::uint16_t port() const { return port_; }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

// A started server on 127.0.0.1 with an ephemeral port; `url()` is what RpcClient takes.
struct TestServer {
  explicit TestServer(daemon::ServerOptions options = {});
  jsonrpc::Dispatcher dispatcher;
  daemon::RpcServer server;
  [[nodiscard]] std::uint16_t port() const { return server.port(); }
  [[nodiscard]] std::string url() const { return "http://127.0.0.1:" + std::to_string(port()); }
};

// blob requests the test dispatcher has answered so far (all servers of the process): lets a
// test wait for the server to have worked through requests instead of sleeping.
std::atomic<int>& blobs_served();

// Polls `condition` every 5 ms until true or `limit` passes.
template <class Condition>
bool eventually(Condition condition, std::chrono::milliseconds limit = 3s) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

}  // namespace rheovane::rpc_testing
