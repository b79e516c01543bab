// The JSON-RPC transport on Boost.Beast, after Beast's "advanced server" example: a listener, one
// http_session per connection on its own strand, upgraded to a websocket_session on /ws. All
// Beast code of the daemon lives in this file (it compiles slowly); what is answered is decided
// by http_routes (pure) and the Dispatcher (pure).
#include "rheovane/daemon/rpc_server.hpp"

#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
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

#include "http_routes.hpp"

namespace rheovane::daemon {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = beast::error_code;

std::string endpoint_text(const tcp::endpoint& endpoint) {
  const auto address = endpoint.address();
  const auto host = address.is_v6() ? "[" + address.to_string() + "]" : address.to_string();
  return host + ":" + std::to_string(endpoint.port());
}

std::string peer_of(const tcp::socket& socket) {
  error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  return ec ? std::string("unknown peer") : endpoint_text(endpoint);
}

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

class WebSocketSession;

struct ServerState {
  ServerState(const jsonrpc::Dispatcher& d, ServerOptions o) : dispatcher(d), options(std::move(o)) {}

  const jsonrpc::Dispatcher& dispatcher;
  const ServerOptions options;
  std::atomic<bool> stopping{false};
  std::atomic<std::size_t> dropped{0};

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

// ---------------------------------------------------------------------------------------------
// websocket_session: each message is a JSON-RPC request; replies and broadcast notifications
// share one write queue. Notifications beyond queue_limit are dropped (and counted) so that a
// client that stops reading never blocks the broadcaster; replies are never dropped, instead
// reading pauses while the queue is full.

class WebSocketSession final : public Session {
 public:
  WebSocketSession(tcp::socket&& socket, ServerState& state, std::string peer)
      : ws_(std::move(socket)), state_(state), peer_(std::move(peer)) {}

  void run(http::request<http::string_body> upgrade) {
    upgrade_ = std::move(upgrade);
    // Registered before the handshake reply goes out, so a client that has seen the handshake
    // complete is guaranteed to receive the next broadcast.
    if (!state_.track_websocket(self<WebSocketSession>(), shared_from_this())) return;
    net::dispatch(ws_.get_executor(), beast::bind_front_handler(&WebSocketSession::on_run, self<WebSocketSession>()));
  }

  // The CallContext.peer of this session's requests (set at construction, never changed).
  [[nodiscard]] const std::string& peer() const { return peer_; }

  // Thread-safe, never blocks.
  void send_notification(const std::shared_ptr<const std::string>& text) {
    if (pending_notifications_.fetch_add(1) >= state_.options.queue_limit) {
      pending_notifications_.fetch_sub(1);
      state_.dropped.fetch_add(1);
      return;
    }
    net::post(ws_.get_executor(), [session = self<WebSocketSession>(), text] { session->enqueue(text, true); });
  }

  void shutdown() override {
    net::post(ws_.get_executor(), [session = self<WebSocketSession>()] { session->close_politely(); });
  }

  void force_close() override { beast::get_lowest_layer(ws_).close(); }

 private:
  struct Outgoing {
    std::shared_ptr<const std::string> text;
    bool is_notification;
  };

  void on_run() {
    // Beast's websocket has its own timeouts; the tcp_stream's must be off.
    beast::get_lowest_layer(ws_).expires_never();
    auto timeouts = websocket::stream_base::timeout::suggested(beast::role_type::server);
    timeouts.handshake_timeout = std::chrono::seconds(state_.options.timeout_s);
    ws_.set_option(timeouts);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "rheovaned"); }));
    ws_.read_message_max(state_.options.body_limit);
    ws_.async_accept(upgrade_, beast::bind_front_handler(&WebSocketSession::on_accept, self<WebSocketSession>()));
  }

  void on_accept(error_code ec) {
    if (ec) return;
    accepted_ = true;
    if (closing_) return close_politely();
    do_read();
    if (!queue_.empty() && !writing_) do_write();
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WebSocketSession::on_read, self<WebSocketSession>()));
  }

  void on_read(error_code ec, std::size_t /*bytes*/) {
    if (ec) {
      // closed by the peer, message_too_big (Beast already sent close 1009), or cut by stop()
      closing_ = true;
      return;
    }
    const auto request = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (auto reply = state_.dispatcher.handle(request, jsonrpc::CallContext{"websocket", peer_})) {
      enqueue(std::make_shared<const std::string>(std::move(*reply)), false);
    }
    if (closing_) return;
    if (queue_.size() >= state_.options.queue_limit) {
      read_paused_ = true;  // back-pressure: resume when the client has read its replies
      return;
    }
    do_read();
  }

  void enqueue(std::shared_ptr<const std::string> text, bool is_notification) {
    if (closing_) {
      if (is_notification) pending_notifications_.fetch_sub(1);
      return;
    }
    queue_.push_back({std::move(text), is_notification});
    if (accepted_ && !writing_) do_write();
  }

  void do_write() {
    writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(*queue_.front().text),
                    beast::bind_front_handler(&WebSocketSession::on_write, self<WebSocketSession>()));
  }

  void on_write(error_code ec, std::size_t /*bytes*/) {
    if (queue_.front().is_notification) pending_notifications_.fetch_sub(1);
    queue_.pop_front();
    writing_ = false;
    if (ec) return drop_queue();
    if (!queue_.empty()) return do_write();
    if (read_paused_ && !closing_) {
      read_paused_ = false;
      do_read();
    }
  }

  void drop_queue() {
    closing_ = true;
    // A message being written stays at the front: its on_write still has to pop it.
    const std::size_t in_flight = writing_ ? 1 : 0;
    while (queue_.size() > in_flight) {
      if (queue_.back().is_notification) pending_notifications_.fetch_sub(1);
      queue_.pop_back();
    }
  }

  void close_politely() {
    closing_ = true;
    if (!accepted_ || close_sent_) return;  // before the handshake, on_accept sees closing_ and comes back
    close_sent_ = true;
    ws_.async_close(websocket::close_code::going_away,
                    beast::bind_front_handler(&WebSocketSession::on_close, self<WebSocketSession>()));
  }

  void on_close(error_code /*ec*/) { drop_queue(); }

  websocket::stream<beast::tcp_stream> ws_;
  ServerState& state_;
  std::string peer_;
  http::request<http::string_body> upgrade_;
  beast::flat_buffer buffer_;
  std::deque<Outgoing> queue_;
  std::atomic<std::size_t> pending_notifications_{0};  // posted or queued, not yet written
  bool accepted_ = false;
  bool writing_ = false;
  bool read_paused_ = false;
  bool closing_ = false;
  bool close_sent_ = false;
};

// ---------------------------------------------------------------------------------------------
// http_session: one request at a time (no pipelining), each read under the idle timeout and the
// body limit; /ws upgrades hand the socket to a WebSocketSession.

class HttpSession final : public Session {
 public:
  HttpSession(tcp::socket&& socket, ServerState& state)
      : peer_(peer_of(socket)), stream_(std::move(socket)), state_(state) {}

  void run() {
    if (!state_.track(shared_from_this())) return;
    // The acceptor hands us a socket on our own strand; start there so every handler of this
    // session runs serialised without locks.
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, self<HttpSession>()));
  }

  void shutdown() override {
    net::post(stream_.get_executor(), [session = self<HttpSession>()] {
      session->closing_ = true;
      error_code ignored;
      session->stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
      session->stream_.close();
    });
  }

  void force_close() override { stream_.close(); }

 private:
  void do_read() {
    if (closing_) return;
    parser_.emplace();
    parser_->body_limit(state_.options.body_limit);
    stream_.expires_after(std::chrono::seconds(state_.options.timeout_s));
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
    if (websocket::is_upgrade(request) && request.target() == http_routes::websocket_path) {
      std::make_shared<WebSocketSession>(stream_.release_socket(), state_, peer_)->run(std::move(request));
      return;
    }
    const http_routes::Request view{std::string(request.method_string()), std::string(request.target()),
                                    std::string(request[http::field::content_type]), std::move(request.body())};
    const auto reply = http_routes::route(view, state_.dispatcher, jsonrpc::CallContext{"http", peer_});
    send(reply, request.version(), request.keep_alive());
  }

  void send(const http_routes::Reply& reply, unsigned version, bool keep_alive) {
    auto response = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(reply.status), version);
    response->set(http::field::server, "rheovaned");
    if (!reply.content_type.empty()) response->set(http::field::content_type, reply.content_type);
    if (!reply.allow.empty()) response->set(http::field::allow, reply.allow);
    response->keep_alive(keep_alive && !state_.stopping);
    response->body() = reply.body;
    response->prepare_payload();
    response_ = response;
    stream_.expires_after(std::chrono::seconds(state_.options.timeout_s));
    http::async_write(stream_, *response,
                      beast::bind_front_handler(&HttpSession::on_write, self<HttpSession>(), response->need_eof()));
  }

  void on_write(bool close, error_code ec, std::size_t /*bytes*/) {
    response_.reset();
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
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    drain_buffer_.resize(64 * 1024);
    drain_budget_ = 4 * state_.options.body_limit + (1 << 20);
    stream_.expires_after(std::chrono::seconds(2));
    do_drain();
  }

  void do_drain() {
    stream_.async_read_some(net::buffer(drain_buffer_),
                            beast::bind_front_handler(&HttpSession::on_drain, self<HttpSession>()));
  }

  void on_drain(error_code ec, std::size_t bytes) {
    if (ec || closing_ || bytes >= drain_budget_) return stream_.close();
    drain_budget_ -= bytes;
    do_drain();
  }

  void close_send() {
    error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  }

  std::string peer_;
  beast::tcp_stream stream_;
  ServerState& state_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<void> response_;
  std::vector<char> drain_buffer_;
  std::size_t drain_budget_ = 0;
  bool draining_ = false;
  bool closing_ = false;
};

// ---------------------------------------------------------------------------------------------
// listener: accepts connections, each onto a fresh strand.

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(net::io_context& ioc, ServerState& state) : ioc_(ioc), acceptor_(net::make_strand(ioc)), state_(state) {}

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
    std::make_shared<HttpSession>(std::move(socket), state_)->run();
    do_accept();
  }

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  ServerState& state_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------

struct RpcServer::Impl {
  Impl(const jsonrpc::Dispatcher& dispatcher, ServerOptions options)
      : state(dispatcher, std::move(options)), ioc(std::max(1, state.options.threads)) {}

  void run_io_thread() {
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
  if (options.threads < 1 || options.queue_limit < 1 || options.body_limit < 1 || options.timeout_s < 1) {
    throw std::invalid_argument("RpcServer: threads, queue_limit, body_limit and timeout_s must all be at least 1");
  }
  impl_->listener = std::make_shared<Listener>(impl_->ioc, impl_->state);
  impl_->bound_port = impl_->listener->listen(options.address, options.port);
  impl_->started = true;
  impl_->listener->run();
  impl_->running_threads = options.threads;
  for (int i = 0; i < options.threads; ++i) impl_->threads.emplace_back([this] { impl_->run_io_thread(); });
}

void RpcServer::stop() {
  for (const auto& thread : impl_->threads) {
    if (thread.get_id() == std::this_thread::get_id()) {
      throw std::logic_error("RpcServer::stop() called from one of its own I/O threads (a JSON-RPC handler?): "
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
