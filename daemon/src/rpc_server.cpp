// The JSON-RPC transport on Boost.Beast, after Beast's "advanced server (flex)" example: a
// listener, one http_session per connection on its own strand, upgraded to a websocket_session on
// /ws; both are templates on the stream, plain TCP or TLS ([server] tls_cert). All
// Beast code of the daemon lives in this file (it compiles slowly); what is answered is decided
// by http_routes (pure) and the Dispatcher (pure).
#include "rheovane/daemon/rpc_server.hpp"

#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "rpc_session.hpp"
#include "rpc_websocket_session.hpp"
#include "tls_context.hpp"

namespace rheovane::daemon {
namespace {

using namespace rpc_detail;

// ---------------------------------------------------------------------------------------------
// http_session: one request at a time (no pipelining), each read under the idle timeout and the
// body limit; /ws upgrades hand the socket to a WebSocketSession.

// Stream: PlainStream, or TlsStream when [server] tls_cert is set (then the TLS handshake comes
// first, under the header timeout, and a client that does not speak TLS is closed).
template <class Stream>
class HttpSession final : public Session {
 public:
  HttpSession(Stream&& stream, std::string peer, ServerState& state, ConnectionLimiter::Slot slot)
      : peer_(std::move(peer)),
        stream_(std::move(stream)),
        state_(state),
        slot_(std::move(slot)),
        bucket_(state.options.rate_per_s, state.options.rate_burst) {}

  void run() {
    if (!state_.track(shared_from_this())) return;
    // The acceptor hands us a socket on our own strand; start there so every handler of this
    // session runs serialised without locks.
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::start, self<HttpSession>()));
  }

  void shutdown() override {
    net::post(stream_.get_executor(), [session = self<HttpSession>()] {
      session->closing_ = true;
      error_code ignored;
      session->tcp_layer().socket().shutdown(tcp::socket::shutdown_both, ignored);
      session->tcp_layer().close();
    });
  }

  void force_close() override { tcp_layer().close(); }

 private:
  beast::tcp_stream& tcp_layer() { return beast::get_lowest_layer(stream_); }

  void start() {
    if constexpr (is_tls_stream<Stream>) {
      tcp_layer().expires_after(std::chrono::seconds(state_.options.header_timeout_s));
      stream_.async_handshake(net::ssl::stream_base::server,
                              beast::bind_front_handler(&HttpSession::on_handshake, self<HttpSession>()));
    } else {
      do_read();
    }
  }

  // A client that does not speak TLS (plain http:// to an https port) fails here and is closed
  // without an answer: nothing readable can be sent to it over a TLS-only port.
  void on_handshake(error_code ec) {
    if (ec) {
      if (ec != net::error::operation_aborted && ec != beast::error::timeout) {
        log_throttled(state_.last_flood_log_ms, "TLS handshake with " + peer_ + " failed (" + ec.message() +
                                                    "); a client of this port must use https:// or wss://");
      }
      return tcp_layer().close();
    }
    do_read();
  }

  // Two clocks: the idle timeout until a request's first byte, then the header timeout until
  // its headers are complete (a slowloris client trickling header bytes is cut at that).
  void do_read() {
    if (closing_) return;
    parser_.emplace();
    parser_->body_limit(state_.options.body_limit);
    if (buffer_.size() > 0) {
      first_byte_ = RequestStages::Clock::now();
      return read_header();
    }
    tcp_layer().expires_after(std::chrono::seconds(state_.options.timeout_s));
    stream_.async_read_some(buffer_.prepare(4096), [session = self<HttpSession>()](error_code ec, std::size_t bytes) {
      if (ec == net::error::eof) ec = http::error::end_of_stream;
      if (ec) return session->on_read(ec, 0);
      session->first_byte_ = RequestStages::Clock::now();
      session->buffer_.commit(bytes);
      session->read_header();
    });
  }

  void read_header() {
    tcp_layer().expires_after(std::chrono::seconds(state_.options.header_timeout_s));
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&HttpSession::on_header, self<HttpSession>()));
  }

  // Headers first, so a client that sent "Expect: 100-continue" (curl does, for bodies over
  // 1 KiB) gets its go-ahead instead of waiting a second; limit errors surface here too.
  void on_header(error_code ec, std::size_t bytes) {
    if (ec || parser_->is_done()) return on_read(ec, bytes);
    if (beast::iequals(parser_->get()[http::field::expect], "100-continue")) {
      static constexpr std::string_view go_ahead = "HTTP/1.1 100 Continue\r\n\r\n";
      return net::async_write(stream_, net::buffer(go_ahead.data(), go_ahead.size()),
                              [session = self<HttpSession>()](error_code write_ec, std::size_t) {
                                if (write_ec) return;
                                session->read_body();
                              });
    }
    read_body();
  }

  void read_body() {
    tcp_layer().expires_after(std::chrono::seconds(state_.options.timeout_s));
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, self<HttpSession>()));
  }

  void on_read(error_code ec, std::size_t /*bytes*/) {
    if (ec == http::error::end_of_stream) return close_send();
    if (ec == http::error::body_limit) return reply_and_close(http_routes::payload_too_large(state_.options.body_limit));
    if (ec == beast::error::timeout || ec == net::error::operation_aborted || closing_) return;
    if (ec.category() == http::make_error_code(http::error::bad_target).category()) {  // any other HTTP parse error
      return reply_and_close(http_routes::bad_http_request(ec.message()));
    }
    if (ec) return;  // reset by peer, etc.

    auto request = parser_->release();
    jsonrpc::CallContext ctx{"http", peer_, "", ""};
    std::string token;
    if (auto refusal = admit(request, ctx, token)) return send(*refusal, request.version(), request.keep_alive());
    if (websocket::is_upgrade(request) && request.target() == http_routes::websocket_path) {
      tcp_layer().expires_never();  // the WebSocket session keeps its own timeouts
      std::make_shared<BasicWebSocketSession<Stream>>(std::move(stream_), state_, peer_, std::move(token), std::move(slot_))
          ->run(std::move(request));
      return;
    }
    dispatch(request, std::move(ctx));
  }

  // Origin, token and rate, before anything is routed: a refusal to send, or nullopt and the
  // caller's identity in `ctx`. Only the API paths (/rpc, /ws) need a token.
  std::optional<http_routes::Reply> admit(const http::request<http::string_body>& request, jsonrpc::CallContext& ctx,
                                          std::string& token) {
    if (!bucket_.take()) {
      state_.refused("rate.limited", peer_, "HTTP requests faster than [server] rate_per_s");
      return http_routes::too_many_requests(state_.options.rate_per_s);
    }
    const std::string target(request.target());
    if (!http_routes::is_api_target(target)) return std::nullopt;
    const std::string origin(request[http::field::origin]);
    if (!http_routes::origin_allowed(origin, state_.port, state_.options.allowed_origins)) {
      state_.refused("origin.refused", peer_, "Origin '" + origin + "' on " + target);
      return http_routes::forbidden_origin(origin);
    }
    token = http_routes::bearer_token(std::string(request[http::field::authorization]));
    // A browser cannot set Authorization on a WebSocket handshake: it offers the token as a
    // subprotocol ("rheovane.v1, bearer.TOKEN"), checked the same way (SECURITY.md).
    if (token.empty() && websocket::is_upgrade(request)) {
      token = http_routes::websocket_protocol_token(std::string(request[http::field::sec_websocket_protocol]));
    }
    if (!state_.identify(token, ctx)) {
      state_.refused("auth.refused", peer_, (token.empty() ? "no token" : "unknown token") + std::string(" on ") + target);
      return http_routes::unauthorized(!token.empty());
    }
    return std::nullopt;
  }

  // Routes on a worker (never on this I/O thread); the reply comes back to the strand.
  void dispatch(http::request<http::string_body>& request, jsonrpc::CallContext ctx) {
    const unsigned version = request.version();
    const bool keep_alive = request.keep_alive();
    const Lane lane = lane_for(request.body());
    stages_.reset();
    if (RequestStages::wanted(request.body())) {
      stages_.emplace();
      stages_->method = http_routes::peek_method(request.body());
      stages_->lane = lane;
      stages_->first_byte = first_byte_;
      stages_->read_done = RequestStages::Clock::now();
    }
    const bool timed = stages_.has_value();
    http_routes::Request view{std::string(request.method_string()), std::string(request.target()),
                              std::string(request[http::field::content_type]), std::move(request.body()),
                              std::string(request[http::field::accept]), std::string(request[http::field::if_none_match])};
    tcp_layer().expires_never();  // a long handler is not an idle client; send() sets the write's timeout
    const bool queued = state_.workers.submit(lane, [session = self<HttpSession>(), view = std::move(view),
                                                     ctx = std::move(ctx), version, keep_alive, timed] {
      const auto started = timed ? RequestStages::Clock::now() : RequestStages::Clock::time_point{};
      auto reply = http_routes::route(view, session->state_.dispatcher, ctx, session->state_.static_files);
      const auto handled = timed ? RequestStages::Clock::now() : RequestStages::Clock::time_point{};
      net::post(session->stream_.get_executor(), [session, reply = std::move(reply), version, keep_alive, started,
                                                  handled]() mutable {
        if (session->stages_) {
          session->stages_->started = started;
          session->stages_->handled = handled;
        }
        session->send(std::move(reply), version, keep_alive);
      });
    });
    if (!queued) {
      stages_.reset();
      send(http_routes::overloaded("every request worker is busy and the queue is full ([server] workers, "
                                   "worker_queue_limit)"),
           version, keep_alive);
    }
  }

  // Takes the reply by value: a batch's body of several MiB is moved into the response, not
  // copied on the I/O thread.
  void send(http_routes::Reply reply, unsigned version, bool keep_alive) {
    if (stages_) stages_->sending = RequestStages::Clock::now();
    auto response = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(reply.status), version);
    response->set(http::field::server, "rheovaned");
    if (!reply.content_type.empty()) response->set(http::field::content_type, reply.content_type);
    if (!reply.allow.empty()) response->set(http::field::allow, reply.allow);
    if (!reply.www_authenticate.empty()) response->set(http::field::www_authenticate, reply.www_authenticate);
    if (!reply.retry_after.empty()) response->set(http::field::retry_after, reply.retry_after);
    for (const auto& [name, value] : reply.headers) response->set(name, value);
    response->keep_alive(keep_alive && !state_.stopping);
    response->body() = std::move(reply.body);
    response->prepare_payload();
    response_ = response;
    tcp_layer().expires_after(std::chrono::seconds(state_.options.timeout_s));
    http::async_write(stream_, *response,
                      beast::bind_front_handler(&HttpSession::on_write, self<HttpSession>(), response->need_eof()));
  }

  void on_write(bool close, error_code ec, std::size_t /*bytes*/) {
    response_.reset();
    if (stages_ && !ec) {
      stages_->written = RequestStages::Clock::now();
      stages_->log(peer_);
    }
    stages_.reset();
    if (ec) return;
    if (close) return draining_ ? drain() : close_send();
    do_read();
  }

  // An error reply to a request whose body we will not read: send it, then read and discard
  // what the client is still sending, so our close does not reset the connection before the
  // client has read the reply.
  void reply_and_close(const http_routes::Reply& reply) {
    draining_ = true;
    send(reply, 11, false);
  }

  void drain() {
    error_code ignored;
    tcp_layer().socket().shutdown(tcp::socket::shutdown_send, ignored);
    drain_buffer_.resize(64 * 1024);
    drain_budget_ = 4 * state_.options.body_limit + (1 << 20);
    tcp_layer().expires_after(std::chrono::seconds(2));
    do_drain();
  }

  void do_drain() {
    stream_.async_read_some(net::buffer(drain_buffer_),
                            beast::bind_front_handler(&HttpSession::on_drain, self<HttpSession>()));
  }

  void on_drain(error_code ec, std::size_t bytes) {
    if (ec || closing_ || bytes >= drain_budget_) return tcp_layer().close();
    drain_budget_ -= bytes;
    do_drain();
  }

  // The end of a connection: TLS says so first (close_notify, bounded by a short timeout), then
  // the TCP send side is shut.
  void close_send() {
    if constexpr (is_tls_stream<Stream>) {
      tcp_layer().expires_after(std::chrono::seconds(2));
      stream_.async_shutdown([session = self<HttpSession>()](error_code) {
        error_code ignored;
        session->tcp_layer().socket().shutdown(tcp::socket::shutdown_send, ignored);
      });
    } else {
      error_code ignored;
      tcp_layer().socket().shutdown(tcp::socket::shutdown_send, ignored);
    }
  }

  std::string peer_;
  Stream stream_;
  ServerState& state_;
  ConnectionLimiter::Slot slot_;
  TokenBucket bucket_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<void> response_;
  RequestStages::Clock::time_point first_byte_;  // of the request being read
  std::optional<RequestStages> stages_;           // the request in flight, when timed
  std::vector<char> drain_buffer_;
  std::size_t drain_budget_ = 0;
  bool draining_ = false;
  bool closing_ = false;
};

// ---------------------------------------------------------------------------------------------
// listener: accepts connections, each onto a fresh strand.

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // tls: the server context when [server] tls_cert is set, else null (plain HTTP).
  Listener(net::io_context& ioc, ServerState& state, std::shared_ptr<TlsContext> tls)
      : ioc_(ioc), acceptor_(net::make_strand(ioc)), state_(state), tls_(std::move(tls)) {}

  // Throws std::runtime_error with what went wrong and what to do.
  std::uint16_t listen(const std::string& address_text, std::uint16_t port) {
    const auto where = address_text + ":" + std::to_string(port);
    error_code ec;
    const auto address = net::ip::make_address(address_text, ec);
    if (ec) {
      throw std::runtime_error("cannot listen on " + where + ": '" + address_text +
                               "' is not an IP address; use a numeric address such as 127.0.0.1");
    }
    const tcp::endpoint endpoint(address, port);
    acceptor_.open(endpoint.protocol(), ec);
    if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
    if (!ec) acceptor_.bind(endpoint, ec);
    if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
    if (ec) throw std::runtime_error("cannot listen on " + where + ": " + ec.message() + "; " + advice_for(ec));
    return acceptor_.local_endpoint().port();
  }

  void run() { net::dispatch(acceptor_.get_executor(), beast::bind_front_handler(&Listener::do_accept, shared_from_this())); }

  void stop() {
    net::post(acceptor_.get_executor(), [listener = shared_from_this()] {
      error_code ignored;
      listener->acceptor_.close(ignored);
    });
  }

 private:
  static std::string advice_for(const error_code& ec) {
    if (ec == net::error::address_in_use) {
      return "another program (perhaps another rheovaned) is using this port: stop it, or start this one with "
             "another --port";
    }
    if (ec == net::error::access_denied) return "ports below 1024 need privileges: choose a port above 1023 with --port";
    if (ec == boost::system::errc::address_not_available) {
      return "this machine has no interface with that address: use 127.0.0.1 (the daemon serves loopback only)";
    }
    return "check --address and --port";
  }

  void do_accept() {
    acceptor_.async_accept(net::make_strand(ioc_), beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
  }

  void on_accept(error_code ec, tcp::socket socket) {
    if (!acceptor_.is_open() || state_.stopping) return;
    if (ec) {
      // e.g. too many open files: back off instead of spinning on the error
      spdlog::warn("rpc server: accept failed: {}; retrying in 100 ms", ec.message());
      auto timer = std::make_shared<net::steady_timer>(acceptor_.get_executor(), std::chrono::milliseconds(100));
      timer->async_wait([timer, listener = shared_from_this()](error_code) { listener->do_accept(); });
      return;
    }
    Admission why = Admission::admitted;
    if (auto slot = state_.limiter.admit(address_of(socket), why)) {
      auto peer = peer_of(socket);
      if (tls_) {
        std::make_shared<HttpSession<TlsStream>>(TlsStream(std::move(socket), tls_->ssl), std::move(peer), state_,
                                                 std::move(slot))
            ->run();
      } else {
        std::make_shared<HttpSession<PlainStream>>(PlainStream(std::move(socket)), std::move(peer), state_,
                                                   std::move(slot))
            ->run();
      }
    } else {
      refuse_connection(socket, why);
    }
    do_accept();
  }

  // Over a connection limit: a short 503 (it fits the socket's send buffer, so writing it never
  // blocks this thread), then the connection is closed.
  void refuse_connection(tcp::socket& socket, Admission why) {
    const bool total = why == Admission::over_total;
    const std::string limit = total ? "max_connections = " + std::to_string(state_.options.max_connections)
                                    : "max_connections_per_address = " +
                                          std::to_string(state_.options.max_connections_per_address);
    log_throttled(state_.last_flood_log_ms, "connection from " + peer_of(socket) + " refused: [server] " + limit);
    const std::string response = http_routes::too_many_connections_response(limit);
    error_code ignored;
    socket.non_blocking(true, ignored);
    net::write(socket, net::buffer(response), ignored);
    socket.shutdown(tcp::socket::shutdown_send, ignored);
    socket.close(ignored);
  }

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  ServerState& state_;
  std::shared_ptr<TlsContext> tls_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------

struct RpcServer::Impl {
  Impl(const jsonrpc::Dispatcher& dispatcher, ServerOptions options)
      : state(dispatcher, std::move(options)), ioc(std::max(1, state.options.threads)) {}

  void run_io_thread() {
    raise_this_io_threads_priority();
    for (;;) {
      try {
        ioc.run();
        break;
      } catch (const std::exception& e) {
        spdlog::error("rpc server: an I/O handler threw: {}; the I/O thread carries on", e.what());
      }
    }
    const std::lock_guard lock(exit_mutex);
    --running_threads;
    exit_cv.notify_all();
  }

  bool wait_for_threads(std::chrono::milliseconds grace) {
    std::unique_lock lock(exit_mutex);
    return exit_cv.wait_for(lock, grace, [this] { return running_threads == 0; });
  }

  ServerState state;
  net::io_context ioc;
  std::shared_ptr<Listener> listener;
  std::vector<std::thread> threads;
  std::uint16_t bound_port = 0;
  std::mutex lifecycle_mutex;
  bool started = false;
  bool stopped = false;
  std::mutex exit_mutex;
  std::condition_variable exit_cv;
  int running_threads = 0;
};

RpcServer::RpcServer(const jsonrpc::Dispatcher& dispatcher, ServerOptions options)
    : impl_(std::make_unique<Impl>(dispatcher, std::move(options))) {}

RpcServer::~RpcServer() { stop(); }

void RpcServer::start() {
  const std::lock_guard lock(impl_->lifecycle_mutex);
  if (impl_->started) throw std::logic_error("RpcServer::start: already started (a server starts once)");
  const auto& options = impl_->state.options;
  if (options.threads < 1 || options.queue_limit < 1 || options.body_limit < 1 || options.timeout_s < 1 ||
      options.header_timeout_s < 1 || options.ws_idle_timeout_s < 1 || options.workers < 1 ||
      options.max_connections < 1 || options.max_connections_per_address < 1 || !(options.rate_per_s > 0)) {
    throw std::invalid_argument("RpcServer: threads, workers, queue_limit, body_limit, the timeouts, the connection "
                                "limits and rate_per_s must all be at least 1");
  }
  if (options.tls_cert.empty() != options.tls_key.empty()) {
    throw std::runtime_error("[server] tls_cert and tls_key go together: give both (the certificate and its private "
                             "key, PEM) or neither");
  }
  auto tls = options.tls() ? load_tls_context(options.tls_cert, options.tls_key) : nullptr;
  impl_->listener = std::make_shared<Listener>(impl_->ioc, impl_->state, std::move(tls));
  impl_->bound_port = impl_->listener->listen(options.address, options.port);
  impl_->state.port = impl_->bound_port;
  if (const auto& web = impl_->state.static_files; web.root()) {
    spdlog::info("dashboard at GET / from {}", web.root()->string());
  } else {
    std::string looked;
    for (const auto& dir : web.candidates()) looked += " " + dir.string();
    spdlog::warn("dashboard files not found (looked in:{}): GET / answers with a text page", looked);
  }
  impl_->started = true;
  impl_->listener->run();
  impl_->running_threads = options.threads;
  for (int i = 0; i < options.threads; ++i) impl_->threads.emplace_back([this] { impl_->run_io_thread(); });
}

void RpcServer::stop() {
  const bool on_worker = impl_->state.workers.is_worker_thread();
  for (const auto& thread : impl_->threads) {
    if (on_worker || thread.get_id() == std::this_thread::get_id()) {
      throw std::logic_error("RpcServer::stop() called from one of its own I/O threads or handler workers (a JSON-RPC "
                             "handler?): "
                             "it would wait for itself; ask the main thread to stop the server instead");
    }
  }
  const std::lock_guard lock(impl_->lifecycle_mutex);
  if (!impl_->started || impl_->stopped) {
    impl_->stopped = true;
    return;
  }
  impl_->stopped = true;
  impl_->state.stopping = true;
  impl_->listener->stop();
  for (const auto& session : impl_->state.live_sessions()) session->shutdown();
  // Polite first: sessions close and the I/O threads run out of work. A client that does not
  // read (its close frame cannot be written) must not hold the daemon's shutdown hostage.
  if (!impl_->wait_for_threads(std::chrono::milliseconds(impl_->state.options.stop_grace_ms))) {
    impl_->ioc.stop();
  }
  for (auto& thread : impl_->threads) thread.join();
  impl_->threads.clear();
  impl_->state.workers.stop();  // a handler still running finishes; its reply meets a closed session
  // No thread runs now: cut what is left and let the aborted operations release their sessions.
  for (const auto& session : impl_->state.live_sessions()) session->force_close();
  impl_->ioc.restart();
  impl_->ioc.run_for(std::chrono::milliseconds(200));
}

std::uint16_t RpcServer::port() const { return impl_->bound_port; }

bool RpcServer::send_to(const std::string& peer, const jsonrpc::json& notification) {
  if (impl_->state.stopping) return false;
  for (const auto& session : impl_->state.live_websockets()) {
    if (session->peer() != peer) continue;
    session->send_notification(
        std::make_shared<const std::string>(notification.dump(-1, ' ', false, jsonrpc::json::error_handler_t::replace)));
    return true;
  }
  return false;
}

void RpcServer::broadcast(const jsonrpc::json& notification) {
  if (impl_->state.stopping) return;
  const auto text = std::make_shared<const std::string>(notification.dump(-1, ' ', false, jsonrpc::json::error_handler_t::replace));
  for (const auto& session : impl_->state.live_websockets()) session->send_notification(text);
}

std::size_t RpcServer::sessions() const { return impl_->state.live_websockets().size(); }

std::size_t RpcServer::dropped_messages() const { return impl_->state.dropped.load(); }

}  // namespace rheovane::daemon
