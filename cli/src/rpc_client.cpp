// JSON-RPC over HTTP for the CLI, on Beast. Synchronous to the caller, but each step is an async
// operation on a tcp_stream whose expiry is the call's deadline: a daemon that accepts and never
// answers costs the caller `timeout`, not forever.
#include <cctype>
#include "rpc_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <optional>

#include "rheovane/protocols/token_paths.hpp"
#include "tls_client.hpp"

namespace rheovane::cli {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = beast::error_code;

constexpr const char* start_hint = "is the daemon running? start it with 'rheovaned --emulate scenes/surrogate-steel.toml'";

// Runs one async operation to completion on a private io_context. The stream's expiry
// guarantees completion (with beast::error::timeout at worst).
template <class Start>
error_code run_to_completion(net::io_context& ioc, Start&& start) {
  error_code result;
  bool done = false;
  std::forward<Start>(start)([&](error_code ec, auto&&...) {
    result = ec;
    done = true;
  });
  ioc.restart();
  while (!done && ioc.run_one() > 0) {
  }
  return result;
}

bool is_stale_keepalive_error(const error_code& ec) {
  // The daemon closed an idle kept-alive connection before we wrote: nothing was processed.
  return ec == http::error::end_of_stream || ec == net::error::eof || ec == net::error::connection_reset ||
         ec == net::error::broken_pipe;
}

std::string reason_text(const error_code& ec, std::chrono::milliseconds timeout) {
  if (ec == beast::error::timeout) return "no answer within " + std::to_string(timeout.count()) + " ms";
  if (ec == net::error::connection_refused) return "connection refused";
  if (ec == net::error::host_not_found || ec == net::error::host_not_found_try_again) return "unknown host";
  return ec.message();
}

std::string trimmed(std::string text, std::size_t limit = 200) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  if (text.size() > limit) text = text.substr(0, limit) + "...";
  return text;
}

// What a body says for itself in an error: an HTML page by its title (another web server at the
// URL), anything else cut short.
std::string described(const std::string& body, std::size_t limit = 200) {
  std::string lower;
  for (char c : body.substr(0, 4096)) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const auto start = lower.find_first_not_of(" \t\r\n");
  const bool html = start != std::string::npos && (lower.compare(start, 5, "<!doc") == 0 || lower.compare(start, 5, "<html") == 0);
  if (!html) return trimmed(body, limit);
  std::string title;
  if (const auto a = lower.find("<title>"), b = lower.find("</title>"); a != std::string::npos && b != std::string::npos && b > a) {
    title = body.substr(a + 7, std::min<std::size_t>(b - a - 7, 120));
  }
  return "an HTML page" + (title.empty() ? std::string() : " titled '" + title + "'") +
         ", so it is not rheovaned: check --url (the daemon prints its address when it starts)";
}

std::uint16_t parse_port(std::string_view text, const std::string& url) {
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || end != text.data() + text.size() || value == 0 || value > 65535) {
    throw std::invalid_argument("invalid daemon URL '" + url + "': the port must be a number in [1, 65535]");
  }
  return static_cast<std::uint16_t>(value);
}

}  // namespace

DaemonUrl parse_daemon_url(const std::string& url) {
  DaemonUrl parsed;
  std::string_view rest = url;
  if (const auto scheme_end = rest.find("://"); scheme_end != std::string_view::npos) {
    parsed.scheme = std::string(rest.substr(0, scheme_end));
    rest.remove_prefix(scheme_end + 3);
    if (parsed.scheme != "http" && parsed.scheme != "ws" && !is_tls_scheme(parsed.scheme)) {
      throw std::invalid_argument("invalid daemon URL '" + url +
                                  "': use http://host:port or https://host:port (or ws://, wss://host:port/ws)");
    }
  }
  const auto path_start = rest.find('/');
  if (path_start != std::string_view::npos) {
    parsed.path = std::string(rest.substr(path_start));
    rest = rest.substr(0, path_start);
  }
  std::string_view host = rest;
  if (!rest.empty() && rest.front() == '[') {  // [::1]:7410
    const auto close = rest.find(']');
    if (close == std::string_view::npos) throw std::invalid_argument("invalid daemon URL '" + url + "': unclosed '['");
    host = rest.substr(1, close - 1);
    rest.remove_prefix(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') throw std::invalid_argument("invalid daemon URL '" + url + "': expected ':port' after ']'");
      parsed.port = parse_port(rest.substr(1), url);
    }
  } else if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    host = rest.substr(0, colon);
    parsed.port = parse_port(rest.substr(colon + 1), url);
  }
  if (host.empty()) throw std::invalid_argument("invalid daemon URL '" + url + "': no host (e.g. http://127.0.0.1:7410)");
  parsed.host = std::string(host);
  return parsed;
}

// Plain TCP, or TLS over it for an https:// URL; the TLS stream is made anew for each connection
// (an SSL session cannot be reused after its socket closed).
struct RpcClient::Connection {
  net::io_context ioc{1};
  beast::tcp_stream plain{ioc};
  std::shared_ptr<net::ssl::context> tls_context;  // set for https://
  std::optional<beast::ssl_stream<beast::tcp_stream>> tls;
  beast::flat_buffer buffer;
  bool open = false;

  beast::tcp_stream& tcp() { return tls ? beast::get_lowest_layer(*tls) : plain; }
  // f(stream) on the stream requests go over.
  template <class F>
  auto with_stream(F&& f) {
    return tls ? f(*tls) : f(plain);
  }

  void close() {
    error_code ignored;
    tcp().socket().shutdown(tcp::socket::shutdown_both, ignored);
    tcp().close();
    buffer.clear();
    open = false;
  }
};

RpcClient::RpcClient(std::string url, std::chrono::milliseconds timeout)
    : url_(std::move(url)), endpoint_(parse_daemon_url(url_)), timeout_(timeout), connection_(std::make_unique<Connection>()) {
  if (endpoint_.path.empty() || endpoint_.path == "/") endpoint_.path = "/rpc";
  if (is_tls_scheme(endpoint_.scheme)) connection_->tls_context = make_client_tls_context(url_);
  token_ = find_token(endpoint_);
}

std::string find_token(const DaemonUrl& url) {
  if (const char* given = std::getenv("RHEOVANE_TOKEN"); given && *given) return given;
  const bool local = url.host.rfind("127.", 0) == 0 || url.host == "localhost" || url.host == "::1" || url.host == "[::1]";
  if (!local) return "";
  std::ifstream in(token_paths::local_token_file(url.port));
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  return token;
}

RpcClient::~RpcClient() = default;

// A fresh connection to one of `endpoints`, with the TLS handshake for https://, by `deadline`.
void RpcClient::connect(const tcp_endpoints& endpoints, std::chrono::steady_clock::time_point deadline) {
  auto& c = *connection_;
  if (c.tls_context) {
    c.tls.emplace(c.ioc, *c.tls_context);
    if (!expect_host(c.tls->native_handle(), endpoint_.host)) {
      throw ConnectionError("cannot check the TLS certificate of " + url_ + " against host '" + endpoint_.host + "'");
    }
  }
  c.tcp().expires_at(deadline);
  auto ec = run_to_completion(c.ioc, [&](auto handler) { c.tcp().async_connect(endpoints, std::move(handler)); });
  if (ec) {
    c.close();
    throw ConnectionError("cannot reach rheovaned at " + url_ + " (" + reason_text(ec, timeout_) + "): " + start_hint);
  }
  if (c.tls) {
    ec = run_to_completion(c.ioc, [&](auto handler) { c.tls->async_handshake(net::ssl::stream_base::client, std::move(handler)); });
    if (ec) {
      const auto why = ec == beast::error::timeout ? "no TLS handshake within " + std::to_string(timeout_.count()) + " ms"
                                                   : tls_failure_text(c.tls->native_handle(), ec, url_);
      c.close();
      throw ConnectionError(why);
    }
  }
  c.open = true;
}

// One HTTP exchange; retries once, on a fresh connection, only when a kept-alive connection
// turns out to have been closed by the daemon (so the request cannot have been processed).
RpcClient::Reply RpcClient::post_json(const std::string& body, const std::string& method) {
  auto& c = *connection_;
  const auto& endpoint = endpoint_;
  const auto& url = url_;
  const auto timeout = timeout_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (int attempt = 0;; ++attempt) {
    const bool reused = c.open;
    if (!c.open) {
      tcp::resolver resolver(c.ioc);
      error_code ec;
      const auto endpoints = resolver.resolve(endpoint.host, std::to_string(endpoint.port), ec);
      if (ec) throw ConnectionError("cannot reach rheovaned at " + url + " (" + reason_text(ec, timeout) + "): check the URL");
      connect(endpoints, deadline);
    }
    http::request<http::string_body> request{http::verb::post, endpoint.path, 11};
    request.set(http::field::host, endpoint.host + ":" + std::to_string(endpoint.port));
    request.set(http::field::user_agent, "rheovane-cli");
    request.set(http::field::content_type, "application/json");
    if (!token_.empty()) request.set(http::field::authorization, "Bearer " + token_);
    request.keep_alive(true);
    request.body() = body;
    request.prepare_payload();

    http::response_parser<http::string_body> parser;
    parser.body_limit(64 * 1024 * 1024);
    c.tcp().expires_at(deadline);
    auto ec = c.with_stream([&](auto& stream) {
      auto e = run_to_completion(c.ioc, [&](auto handler) { http::async_write(stream, request, std::move(handler)); });
      if (!e) e = run_to_completion(c.ioc, [&](auto handler) { http::async_read(stream, c.buffer, parser, std::move(handler)); });
      return e;
    });
    if (!ec) {
      auto response = parser.release();
      if (!response.keep_alive()) c.close();
      return Reply{response.result_int(), std::move(response.body())};
    }
    c.close();
    if (reused && attempt == 0 && is_stale_keepalive_error(ec)) continue;
    if (ec == beast::error::timeout) {
      throw ConnectionError("rheovaned at " + url + " accepted the connection but did not answer '" + method + "' within " +
                            std::to_string(timeout.count()) + " ms: the daemon may be busy; retry with a longer timeout");
    }
    throw ConnectionError("lost the connection to rheovaned at " + url + " during '" + method + "' (" +
                          reason_text(ec, timeout) + "): " + start_hint +
                          (c.tls ? std::string() : " (a daemon with [server] tls_cert speaks https:// only)"));
  }
}

json RpcClient::call(const std::string& method, json params) {
  const auto id = next_id_++;
  const auto body = json{{"jsonrpc", "2.0"}, {"method", method}, {"params", std::move(params)}, {"id", id}}.dump();
  const auto exchange = post_json(body, method);
  if (exchange.status == 401) {
    throw ProtocolError("rheovaned at " + url_ + " refused '" + method + "': " + trimmed(exchange.body, 600));
  }
  if (exchange.status != 200) {
    throw ProtocolError("the server at " + url_ + " answered '" + method + "' with HTTP " + std::to_string(exchange.status) +
                        (exchange.body.empty() ? std::string() : ": " + described(exchange.body)));
  }
  const auto response = json::parse(exchange.body, nullptr, false);
  if (response.is_discarded() || !response.is_object()) {
    throw ProtocolError("the server at " + url_ + " answered '" + method + "' with something that is not a JSON-RPC response: " +
                        described(exchange.body));
  }
  if (const auto error = response.find("error"); error != response.end() && error->is_object()) {
    throw RpcCallError(error->value("code", 0), error->value("message", std::string("(no message)")),
                       error->contains("data") ? error->at("data") : json(nullptr));
  }
  if (response.value("id", json()) != json(id) || !response.contains("result")) {
    throw ProtocolError("rheovaned at " + url_ + " answered '" + method + "' with a response for another request: " +
                        trimmed(exchange.body));
  }
  return response.at("result");
}

void RpcClient::notify(const std::string& method, json params) {
  const auto body = json{{"jsonrpc", "2.0"}, {"method", method}, {"params", std::move(params)}}.dump();
  const auto exchange = post_json(body, method);
  if (exchange.status != 204 && exchange.status != 200) {
    throw ProtocolError("rheovaned at " + url_ + " answered notification '" + method + "' with HTTP " +
                        std::to_string(exchange.status) + (exchange.body.empty() ? std::string() : ": " + trimmed(exchange.body)));
  }
}

}  // namespace rheovane::cli
