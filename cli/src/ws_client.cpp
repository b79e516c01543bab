// WebSocket client on Beast. One private io_context, run only inside our calls; a read that times
// out stays pending and is picked up by the next read, so no message is lost to a timeout and the
// stream is never left in Beast's "operation aborted" state.
#include "ws_client.hpp"

#include "tls_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <deque>
#include <optional>

namespace rheovane::cli {
namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = beast::error_code;
using clock = std::chrono::steady_clock;
using PlainWs = websocket::stream<beast::tcp_stream>;
using TlsWs = websocket::stream<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace

struct WsClient::Impl {
  Impl(std::string u, std::chrono::milliseconds t) : url(std::move(u)), endpoint(parse_daemon_url(url)), timeout(t) {
    if (endpoint.path.empty() || endpoint.path == "/") endpoint.path = "/ws";
    if (is_tls_scheme(endpoint.scheme)) {  // wss:// or https://: the same checks as RpcClient's
      tls_context = make_client_tls_context(url);
      tls.emplace(ioc, *tls_context);
      if (!expect_host(tls->next_layer().native_handle(), endpoint.host)) {
        throw ConnectionError("cannot check the TLS certificate of " + url + " against host '" + endpoint.host + "'");
      }
    } else {
      plain.emplace(ioc);
    }
  }

  // f(websocket stream), whichever this connection has.
  template <class F>
  decltype(auto) with_ws(F&& f) {
    return tls ? f(*tls) : f(*plain);
  }
  beast::tcp_stream& tcp_layer() { return tls ? beast::get_lowest_layer(*tls) : beast::get_lowest_layer(*plain); }

  // wss: the TLS handshake between the TCP connect and the WebSocket upgrade.
  void tls_handshake() {
    if (!tls) return;
    bool done = false;
    error_code ec;
    tcp_layer().expires_after(timeout);
    tls->next_layer().async_handshake(net::ssl::stream_base::client, [&](error_code e) {
      ec = e;
      done = true;
    });
    run_until(done, clock::now() + timeout + std::chrono::seconds(1));
    if (ec) throw ConnectionError(tls_failure_text(tls->next_layer().native_handle(), ec, url));
  }

  // Runs the io_context until `done` or the deadline; returns whether `done`.
  bool run_until(const bool& done, clock::time_point deadline) {
    while (!done) {
      if (ioc.stopped()) ioc.restart();
      if (ioc.run_one_until(deadline) == 0 && clock::now() >= deadline) break;
    }
    return done;
  }

  void connect() {
    tcp::resolver resolver(ioc);
    error_code ec;
    const auto endpoints = resolver.resolve(endpoint.host, std::to_string(endpoint.port), ec);
    if (ec) throw ConnectionError("cannot reach rheovaned at " + url + " (" + ec.message() + "): check the URL");
    auto& socket_layer = tcp_layer();
    socket_layer.expires_after(timeout);
    bool done = false;
    socket_layer.async_connect(endpoints, [&](error_code e, const tcp::endpoint&) {
      ec = e;
      done = true;
    });
    run_until(done, clock::now() + timeout + std::chrono::seconds(1));
    if (ec) {
      const auto why = ec == beast::error::timeout ? "no answer within " + std::to_string(timeout.count()) + " ms" : ec.message();
      throw ConnectionError("cannot reach rheovaned at " + url + " (" + why +
                            "): is the daemon running? start it with 'rheovaned --emulate scenes/surrogate-steel.toml'");
    }
    tls_handshake();
    done = false;
    const auto token = find_token(endpoint);
    with_ws([&](auto& ws) {
      if (!token.empty()) {
        ws.set_option(websocket::stream_base::decorator([token](websocket::request_type& request) {
          request.set(beast::http::field::authorization, "Bearer " + token);
        }));
      }
      ws.async_handshake(endpoint.host + ":" + std::to_string(endpoint.port), endpoint.path, [&](error_code e) {
        ec = e;
        done = true;
      });
    });
    run_until(done, clock::now() + timeout + std::chrono::seconds(1));
    if (ec) throw ConnectionError("rheovaned at " + url + " refused the WebSocket handshake on " + endpoint.path + ": " + ec.message());
    // From here on, Beast's websocket timeouts apply, not the tcp_stream's.
    socket_layer.expires_never();
    with_ws([](auto& ws) {
      ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
      ws.read_message_max(64 * 1024 * 1024);
      ws.text(true);
    });
    open = true;
  }

  // A message straight from the socket (not the inbox), or nullopt at the deadline.
  std::optional<std::string> read_socket(clock::time_point deadline) {
    if (!open) throw ConnectionError("the WebSocket connection to " + url + " is closed");
    if (!read_pending) {
      read_pending = true;
      read_done = false;
      with_ws([this](auto& ws) {
        ws.async_read(buffer, [this](error_code e, std::size_t) {
          read_ec = e;
          read_done = true;
        });
      });
    }
    if (!run_until(read_done, deadline)) return std::nullopt;
    read_pending = false;
    if (read_ec) {
      open = false;
      const auto reason = with_ws([](auto& ws) { return ws.reason(); });
      throw ConnectionError("rheovaned at " + url + " closed the WebSocket (" + read_ec.message() +
                            (reason.code != websocket::close_code::none ? ", close code " + std::to_string(reason.code) : "") +
                            (reason.reason.empty() ? std::string() : ": " + std::string(reason.reason.c_str())) + ")");
    }
    auto text = beast::buffers_to_string(buffer.data());
    buffer.consume(buffer.size());
    return text;
  }

  void write(const std::string& text) {
    if (!open) throw ConnectionError("the WebSocket connection to " + url + " is closed");
    bool done = false;
    error_code ec;
    with_ws([&](auto& ws) {
      ws.async_write(net::buffer(text), [&](error_code e, std::size_t) {
        ec = e;
        done = true;
      });
    });
    if (!run_until(done, clock::now() + timeout)) {
      // A write we cannot finish leaves the stream unusable: cut it.
      tcp_layer().close();
      run_until(done, clock::now() + std::chrono::seconds(1));
      open = false;
      throw ConnectionError("could not send to rheovaned at " + url + " within " + std::to_string(timeout.count()) + " ms");
    }
    if (ec) {
      open = false;
      throw ConnectionError("could not send to rheovaned at " + url + ": " + ec.message());
    }
  }

  void close_politely(std::chrono::milliseconds limit) {
    if (!open) {
      tcp_layer().close();
      return;
    }
    open = false;
    bool done = false;
    with_ws([&](auto& ws) { ws.async_close(websocket::close_code::normal, [&](error_code) { done = true; }); });
    run_until(done, clock::now() + limit);
    tcp_layer().close();
    // Let the cancelled operations finish while their handlers (and `done`) are still alive.
    run_until(done, clock::now() + std::chrono::milliseconds(100));
    if (read_pending) run_until(read_done, clock::now() + std::chrono::milliseconds(100));
  }

  std::string url;
  DaemonUrl endpoint;
  std::chrono::milliseconds timeout;
  net::io_context ioc{1};
  std::shared_ptr<net::ssl::context> tls_context;  // set for wss:// (and https://)
  std::optional<PlainWs> plain;                    // exactly one of these two is set
  std::optional<TlsWs> tls;
  beast::flat_buffer buffer;
  std::deque<std::string> inbox;  // messages read by call() that were not its reply
  bool open = false;
  bool read_pending = false;
  bool read_done = false;
  error_code read_ec;
  std::int64_t next_id = 1;
};

WsClient::WsClient(std::string url, std::chrono::milliseconds timeout)
    : impl_(std::make_unique<Impl>(std::move(url), timeout)) {
  impl_->connect();
}

WsClient::~WsClient() {
  try {
    impl_->close_politely(std::min(impl_->timeout, std::chrono::milliseconds(1000)));
  } catch (...) {  // a destructor must not throw; the socket is closed either way
  }
}

void WsClient::send(const json& message) { impl_->write(message.dump()); }

void WsClient::send_text(const std::string& text) { impl_->write(text); }

std::optional<std::string> WsClient::read_text(std::chrono::milliseconds timeout) {
  if (!impl_->inbox.empty()) {
    auto text = std::move(impl_->inbox.front());
    impl_->inbox.pop_front();
    return text;
  }
  return impl_->read_socket(clock::now() + timeout);
}

std::optional<json> WsClient::read(std::chrono::milliseconds timeout) {
  auto text = read_text(timeout);
  if (!text) return std::nullopt;
  auto message = json::parse(*text, nullptr, false);
  if (message.is_discarded()) throw ProtocolError("rheovaned at " + impl_->url + " sent a message that is not JSON: " + *text);
  return message;
}

json WsClient::call(const std::string& method, json params) {
  const auto id = impl_->next_id++;
  impl_->write(json{{"jsonrpc", "2.0"}, {"method", method}, {"params", std::move(params)}, {"id", id}}.dump());
  const auto deadline = clock::now() + impl_->timeout;
  for (;;) {
    auto text = impl_->read_socket(deadline);
    if (!text) {
      throw ConnectionError("rheovaned at " + impl_->url + " did not answer '" + method + "' within " +
                            std::to_string(impl_->timeout.count()) + " ms");
    }
    auto message = json::parse(*text, nullptr, false);
    const bool is_our_reply = message.is_object() && message.value("id", json()) == json(id) &&
                              (message.contains("result") || message.contains("error"));
    if (!is_our_reply) {
      impl_->inbox.push_back(std::move(*text));
      continue;
    }
    if (const auto error = message.find("error"); error != message.end() && error->is_object()) {
      throw RpcCallError(error->value("code", 0), error->value("message", std::string("(no message)")),
                         error->contains("data") ? error->at("data") : json(nullptr));
    }
    return message.at("result");
  }
}

void WsClient::close() { impl_->close_politely(impl_->timeout); }

bool WsClient::is_open() const { return impl_->open; }

}  // namespace rheovane::cli
