#pragma once
// The RPC server's private pieces shared by its sessions (rpc_server.cpp and
// rpc_websocket_session.hpp): endpoint helpers, the Session base and the ServerState every
// session reads (options, limits, workers, the registry broadcast() and stop() walk).
#include <algorithm>
#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <vector>

#include <spdlog/spdlog.h>

#include "http_routes.hpp"
#include "rheovane/daemon/rpc_server.hpp"
#include "rpc_limits.hpp"
#include "rpc_workers.hpp"

namespace rheovane::daemon::rpc_detail {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = beast::error_code;

// The two streams a session runs on: plain TCP, or TLS over TCP ([server] tls_cert). The sessions
// are templates on it, so both share one code path; only the TLS handshake and close differ.
using PlainStream = beast::tcp_stream;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;
template <class Stream>
inline constexpr bool is_tls_stream = std::is_same_v<Stream, TlsStream>;

inline std::string endpoint_text(const tcp::endpoint& endpoint) {
  const auto address = endpoint.address();
  const auto host = address.is_v6() ? "[" + address.to_string() + "]" : address.to_string();
  return host + ":" + std::to_string(endpoint.port());
}

inline std::string peer_of(const tcp::socket& socket) {
  error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  return ec ? std::string("unknown peer") : endpoint_text(endpoint);
}

inline std::string address_of(const tcp::socket& socket) {
  error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  return ec ? std::string("unknown") : endpoint.address().to_string();
}

// A refusal that can come thousands of times a second (a flood) is logged at most once a second.
inline void log_throttled(std::atomic<std::int64_t>& last_ms, const std::string& text) {
  const auto now = std::chrono::duration_cast<std::chrono::milliseconds>(
                       std::chrono::steady_clock::now().time_since_epoch())
                       .count();
  auto previous = last_ms.load();
  if (now - previous < 1000 || !last_ms.compare_exchange_strong(previous, now)) return;
  spdlog::warn("rpc server: {}", text);
}

// The lane a request's handler runs on (rpc_workers.hpp): safety first, then quick reads.
inline Lane lane_for(std::string_view body) {
  if (http_routes::is_safety_request(body)) return Lane::priority;
  if (http_routes::is_memory_read(body)) return Lane::io_thread;
  return http_routes::is_quick_read(body) ? Lane::quick : Lane::normal;
}

inline const char* lane_name(Lane lane) {
  switch (lane) {
    case Lane::priority: return "priority";
    case Lane::quick: return "quick";
    case Lane::io_thread: return "io_thread";
    case Lane::normal: break;
  }
  return "normal";
}

// Where one small request's time went, stage by stage, for the debug log ("rpc timing" lines,
// which bench/rpc/priority_path.py --stages reads): the I/O thread reading it, the wait for a
// worker of its lane, the handler, the hop back to the I/O thread, the write of the reply.
struct RequestStages {
  using Clock = std::chrono::steady_clock;
  std::string method;
  Lane lane = Lane::normal;
  Clock::time_point first_byte, read_done, started, handled, sending, written;

  // Only small requests are timed (a batch's stages are its own business) and only when the log
  // shows debug lines: otherwise this costs one level check per request.
  static bool wanted(std::string_view body) {
    return spdlog::should_log(spdlog::level::debug) && !http_routes::peek_method(body).empty();
  }
  void log(const std::string& peer) const {
    const auto ms = [](Clock::time_point from, Clock::time_point to) {
      return std::chrono::duration<double, std::milli>(to - from).count();
    };
    spdlog::debug("rpc timing {} lane={} peer={}: read {:.3f} queue {:.3f} handler {:.3f} to_io {:.3f} write {:.3f} "
                  "total {:.3f} ms",
                  method, lane_name(lane), peer, ms(first_byte, read_done),
                  ms(read_done, started), ms(started, handled), ms(handled, sending), ms(sending, written),
                  ms(first_byte, written));
  }
};

// ---------------------------------------------------------------------------------------------
// Shared state: what sessions need from the server, and the registry that lets broadcast() and
// stop() reach live sessions without keeping them alive (weak_ptrs).

class Session : public std::enable_shared_from_this<Session> {
 public:
  virtual ~Session() = default;
  // Thread-safe: ask the session to close politely (posted to its strand).
  virtual void shutdown() = 0;
  // Only when no I/O thread runs: cut the socket so pending operations complete.
  virtual void force_close() = 0;

 protected:
  template <class Derived>
  std::shared_ptr<Derived> self() {
    return std::static_pointer_cast<Derived>(shared_from_this());
  }
};

// What broadcast() and send_to() need of a WebSocket session, whatever its stream.
class WebSocketSession : public Session {
 public:
  // The CallContext.peer of this session's requests (set at construction, never changed).
  [[nodiscard]] virtual const std::string& peer() const = 0;
  // Thread-safe, never blocks.
  virtual void send_notification(const std::shared_ptr<const std::string>& text) = 0;
};

struct ServerState {
  ServerState(const jsonrpc::Dispatcher& d, ServerOptions o)
      : dispatcher(d),
        options(std::move(o)),
        limiter(options.max_connections, options.max_connections_per_address),
        workers(std::max(1, options.workers), std::max<std::size_t>(1, options.worker_queue_limit)) {}

  const jsonrpc::Dispatcher& dispatcher;
  const ServerOptions options;
  const StaticFiles static_files{StaticFiles::default_candidates()};  // the dashboard at GET /
  ConnectionLimiter limiter;
  WorkerPool workers;
  std::uint16_t port = 0;  // the bound port: the daemon's own Origin
  std::atomic<bool> stopping{false};
  std::atomic<std::size_t> dropped{0};
  std::atomic<std::int64_t> last_flood_log_ms{0};

  // The identity a presented token gives, into `ctx`; false when the token is refused.
  bool identify(std::string_view token, jsonrpc::CallContext& ctx) const {
    ctx.principal.clear();
    ctx.role.clear();
    if (!options.authenticate) return true;
    const auto caller = options.authenticate(token);
    if (!caller) return false;
    ctx.principal = caller->principal;
    ctx.role = caller->role;
    return true;
  }
  void refused(const std::string& what, const std::string& peer, const std::string& detail) {
    log_throttled(last_flood_log_ms, what + " from " + peer + ": " + detail);
    if (options.on_refused) options.on_refused(what, peer, detail);
  }

  // Returns false (and the caller closes) when the server is already stopping.
  bool track(const std::shared_ptr<Session>& session) {
    const std::lock_guard lock(mutex_);
    prune();
    sessions_.push_back(session);
    return !stopping;
  }
  bool track_websocket(const std::shared_ptr<WebSocketSession>& session, const std::shared_ptr<Session>& as_session) {
    const std::lock_guard lock(mutex_);
    prune();
    sessions_.push_back(as_session);
    websockets_.push_back(session);
    return !stopping;
  }
  template <class T>
  static std::vector<std::shared_ptr<T>> lock_all(const std::vector<std::weak_ptr<T>>& weak) {
    std::vector<std::shared_ptr<T>> live;
    for (const auto& w : weak) {
      if (auto s = w.lock()) live.push_back(std::move(s));
    }
    return live;
  }
  std::vector<std::shared_ptr<Session>> live_sessions() const {
    const std::lock_guard lock(mutex_);
    return lock_all(sessions_);
  }
  std::vector<std::shared_ptr<WebSocketSession>> live_websockets() const {
    const std::lock_guard lock(mutex_);
    return lock_all(websockets_);
  }

 private:
  void prune() {
    std::erase_if(sessions_, [](const auto& w) { return w.expired(); });
    std::erase_if(websockets_, [](const auto& w) { return w.expired(); });
  }
  mutable std::mutex mutex_;
  std::vector<std::weak_ptr<Session>> sessions_;
  std::vector<std::weak_ptr<WebSocketSession>> websockets_;
};


}  // namespace rheovane::daemon::rpc_detail
