#pragma once
// The WebSocket session of the RPC server (included by rpc_server.cpp only; a header of its own
// to keep each file readable).
#include <deque>
#include <optional>

#include "rpc_session.hpp"

namespace rheovane::daemon::rpc_detail {

// ---------------------------------------------------------------------------------------------
// websocket_session: each message is a JSON-RPC request; replies and broadcast notifications
// share one write queue. Notifications beyond queue_limit are dropped (and counted) so that a
// client that stops reading never blocks the broadcaster; replies are never dropped, instead
// reading pauses while the queue is full.

// Stream: PlainStream or TlsStream (wss; the TLS handshake is done before the upgrade request).
template <class Stream>
class BasicWebSocketSession final : public WebSocketSession {
 public:
  // token: the bearer token of the handshake, checked again for every message (a token revoked
  // while the session is open stops working at once).
  BasicWebSocketSession(Stream&& stream, ServerState& state, std::string peer, std::string token,
                        ConnectionLimiter::Slot slot)
      : ws_(std::move(stream)),
        state_(state),
        peer_(std::move(peer)),
        token_(std::move(token)),
        slot_(std::move(slot)),
        bucket_(state.options.rate_per_s, state.options.rate_burst) {}

  void run(http::request<http::string_body> upgrade) {
    upgrade_ = std::move(upgrade);
    // Registered before the handshake reply goes out, so a client that has seen the handshake
    // complete is guaranteed to receive the next broadcast.
    if (!state_.track_websocket(self<WebSocketSession>(), shared_from_this())) return;
    net::dispatch(ws_.get_executor(), beast::bind_front_handler(&BasicWebSocketSession::on_run, self<BasicWebSocketSession>()));
  }

  [[nodiscard]] const std::string& peer() const override { return peer_; }

  void send_notification(const std::shared_ptr<const std::string>& text) override {
    if (pending_notifications_.fetch_add(1) >= state_.options.queue_limit) {
      pending_notifications_.fetch_sub(1);
      state_.dropped.fetch_add(1);
      return;
    }
    net::post(ws_.get_executor(), [session = self<BasicWebSocketSession>(), text] { session->enqueue(text, true); });
  }

  void shutdown() override {
    net::post(ws_.get_executor(), [session = self<BasicWebSocketSession>()] { session->close_politely(); });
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
    timeouts.handshake_timeout = std::chrono::seconds(state_.options.header_timeout_s);
    timeouts.idle_timeout = std::chrono::seconds(state_.options.ws_idle_timeout_s);
    timeouts.keep_alive_pings = true;  // a live client answers the pings, a dead one is closed
    ws_.set_option(timeouts);
    // A browser that offered rheovane.v1 (with its token beside it) must get it back, or it
    // fails the handshake; the token itself is never echoed.
    const bool select_protocol =
        http_routes::offers_websocket_protocol(std::string(upgrade_[http::field::sec_websocket_protocol]));
    ws_.set_option(websocket::stream_base::decorator([select_protocol](websocket::response_type& res) {
      res.set(http::field::server, "rheovaned");
      if (select_protocol) res.set(http::field::sec_websocket_protocol, http_routes::websocket_protocol);
    }));
    ws_.read_message_max(state_.options.body_limit);
    ws_.async_accept(upgrade_, beast::bind_front_handler(&BasicWebSocketSession::on_accept, self<BasicWebSocketSession>()));
  }

  void on_accept(error_code ec) {
    if (ec) return;
    accepted_ = true;
    if (closing_) return close_politely();
    do_read();
    if (!queue_.empty() && !writing_) do_write();
  }

  void do_read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&BasicWebSocketSession::on_read, self<BasicWebSocketSession>()));
  }

  void on_read(error_code ec, std::size_t /*bytes*/) {
    if (ec) {
      // closed by the peer, message_too_big (Beast already sent close 1009), or cut by stop()
      closing_ = true;
      return;
    }
    auto request = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (!bucket_.take()) {
      state_.refused("rate.limited", peer_, "WebSocket messages faster than [server] rate_per_s");
      return answered(refusal(jsonrpc::code::rate_limited,
                              "rate limited: this connection sent more than " +
                                  std::to_string(static_cast<long>(state_.options.rate_per_s)) +
                                  " messages per second ([server] rate_per_s); slow down or batch the calls"));
    }
    jsonrpc::CallContext ctx{"websocket", peer_, "", ""};
    state_.identify(token_, ctx);  // a revoked token leaves no identity: the authorizer says -32004
    const Lane lane = lane_for(request);
    // One message in flight per session: the next is read when this one is answered.
    const bool queued = state_.workers.submit(lane, [session = self<BasicWebSocketSession>(), request = std::move(request), ctx] {
      auto reply = session->state_.dispatcher.handle(request, ctx);
      net::post(session->ws_.get_executor(), [session, reply = std::move(reply)]() mutable { session->answered(std::move(reply)); });
    });
    if (!queued) {
      answered(refusal(jsonrpc::code::overloaded, "overloaded: every request worker is busy and the queue is full "
                                                  "([server] workers, worker_queue_limit); retry in a moment"));
    }
  }

  static std::optional<std::string> refusal(int code, const std::string& message) {
    return jsonrpc::make_error_response(code, message).dump();
  }

  // On the strand: the reply to the message read last (none for a notification); read the next.
  void answered(std::optional<std::string> reply) {
    if (reply) enqueue(std::make_shared<const std::string>(std::move(*reply)), false);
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
                    beast::bind_front_handler(&BasicWebSocketSession::on_write, self<BasicWebSocketSession>()));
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
                    beast::bind_front_handler(&BasicWebSocketSession::on_close, self<BasicWebSocketSession>()));
  }

  void on_close(error_code /*ec*/) { drop_queue(); }

  websocket::stream<Stream> ws_;
  ServerState& state_;
  std::string peer_;
  std::string token_;
  ConnectionLimiter::Slot slot_;
  TokenBucket bucket_;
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


}  // namespace rheovane::daemon::rpc_detail
