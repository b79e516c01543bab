#pragma once
// The JSON-RPC transport: HTTP (POST /rpc) and WebSocket (/ws) on Boost.Beast, optionally over
// TLS (https, wss), one strand per connection, bounded write queues, timeouts. All method logic lives in the Dispatcher.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {

// Who a bearer token belongs to, as the transport puts it in the CallContext.
struct Caller {
  std::string principal;  // the token's name
  std::string role;       // "observer" | "operator" | "admin"
};
// Maps a presented bearer token ("" when none was sent) to its caller, or nullopt to refuse it.
using Authenticate = std::function<std::optional<Caller>(std::string_view token)>;
// Told about every connection or request refused before the dispatcher saw it (the audit
// trail): what ("auth.refused", "origin.refused", "rate.limited", "connections.limited"), who, why.
using OnRefused = std::function<void(const std::string& what, const std::string& peer, const std::string& detail)>;

struct ServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 7410;          // 0: pick a free port (tests); see RpcServer::port()
  std::size_t body_limit = 1 << 20;   // bytes per HTTP request / WebSocket message (and frame)
  std::size_t queue_limit = 64;       // pending WebSocket writes per session before dropping
  int timeout_s = 30;                 // idle timeout: an HTTP connection waiting for its next request
  int header_timeout_s = 10;          // from a request's first byte to the end of its headers (slowloris)
  int ws_idle_timeout_s = 300;        // a WebSocket with no traffic (pings answered count) is closed
  // I/O threads (accept, read, write; never a handler). Two: while one reads or writes a batch of
  // several MiB, the other serves a small request (bench/rpc/priority_path.py --stages).
  int threads = 2;
  int workers = 4;                    // handler threads; one more each for quick reads and for safety methods
  std::size_t worker_queue_limit = 256;       // requests waiting for a worker before 503 / -32007
  std::size_t max_connections = 512;          // open connections in total (HTTP and WebSocket)
  std::size_t max_connections_per_address = 64;  // from one client address
  double rate_per_s = 500;            // requests per second per connection (token bucket)...
  double rate_burst = 1000;           // ...with bursts up to this many
  std::vector<std::string> allowed_origins;  // browser Origins accepted besides the daemon's own
  Authenticate authenticate;          // empty: no authentication (the CallContext has no identity)
  OnRefused on_refused;               // empty: refusals are only logged
  int stop_grace_ms = 1000;           // stop(): how long sessions may close politely before being cut
  // [server] tls_cert / tls_key (PEM files, both or neither): with them every connection speaks
  // TLS (1.2 at least) and nothing else; start() throws naming a file it cannot use.
  std::string tls_cert;
  std::string tls_key;
  [[nodiscard]] bool tls() const { return !tls_cert.empty() || !tls_key.empty(); }
};

// The dispatcher must outlive the server. Paths: POST /rpc (JSON-RPC over HTTP), GET /ws
// (WebSocket upgrade; each text message is one JSON-RPC request, notifications are pushed),
// GET / (a one-line text page saying where the API is).
class RpcServer {
 public:
  RpcServer(const jsonrpc::Dispatcher& dispatcher, ServerOptions options);
  ~RpcServer();
  RpcServer(const RpcServer&) = delete;
  RpcServer& operator=(const RpcServer&) = delete;

  // Binds and starts the I/O threads; throws std::runtime_error naming address:port on failure.
  void start();
  // Closes the listener and all sessions, joins the threads. Idempotent. Sessions get
  // stop_grace_ms to close politely (WebSocket close frame), then their sockets are cut. Must not
  // be called from a handler (an I/O thread): that throws std::logic_error.
  void stop();
  // Bound port (useful with port 0).
  [[nodiscard]] std::uint16_t port() const;
  // Thread-safe: queues a JSON-RPC notification to every WebSocket session. A session whose
  // queue is full drops the message and counts it (never blocks the caller).
  void broadcast(const jsonrpc::json& notification);
  // Thread-safe, never blocks: queues a notification to the one WebSocket session whose
  // CallContext.peer is `peer` (dropped and counted like broadcast() when its queue is full).
  // False when no such session is open (it closed): live subscriptions use this to forget it.
  bool send_to(const std::string& peer, const jsonrpc::json& notification);
  // WebSocket sessions currently open (the ones broadcast() reaches).
  [[nodiscard]] std::size_t sessions() const;
  // Notifications dropped so far because a WebSocket session's queue was full (all sessions).
  [[nodiscard]] std::size_t dropped_messages() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rheovane::daemon
