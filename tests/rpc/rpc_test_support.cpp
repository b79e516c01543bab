// Raw peers for the RPC tests (Beast and POSIX sockets), all bounded by timeouts.
#include "rpc_test_support.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <stdexcept>
#include <thread>

namespace rheovane::rpc_testing {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

daemon::ServerOptions loopback_ephemeral(daemon::ServerOptions options) {
  options.address = "127.0.0.1";
  options.port = 0;
  return options;
}

}  // namespace

TestServer::TestServer(daemon::ServerOptions options)
    : dispatcher(make_dispatcher()), server(dispatcher, loopback_ephemeral(std::move(options))) {
  server.start();
}

RawResponse http_request(std::uint16_t port, const std::string& method, const std::string& target,
                         const std::string& content_type, const std::string& body, std::chrono::milliseconds timeout) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  RawResponse result;
  stream.expires_after(timeout);
  http::request<http::string_body> request{http::string_to_verb(method), target, 11};
  request.set(http::field::host, "127.0.0.1");
  if (!content_type.empty()) request.set(http::field::content_type, content_type);
  request.body() = body;
  request.prepare_payload();
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(64 * 1024 * 1024);
  stream.async_connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port), [&](beast::error_code ec) {
    if (ec) return;
    http::async_write(stream, request, [&](beast::error_code write_ec, std::size_t) {
      // Even when the write fails (the server refused the body early), try to read the reply.
      (void)write_ec;
      http::async_read(stream, buffer, parser, [&](beast::error_code read_ec, std::size_t) {
        if (read_ec) return;
        const auto& response = parser.get();
        result.status = response.result_int();
        result.content_type = std::string(response[http::field::content_type]);
        result.allow = std::string(response[http::field::allow]);
        result.connection = std::string(response[http::field::connection]);
        result.body = response.body();
      });
    });
  });
  ioc.run();  // the stream's expiry bounds every step
  return result;
}

RawResponse raw_http(std::uint16_t port, const std::string& bytes, std::chrono::milliseconds timeout) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  RawResponse result;
  stream.expires_after(timeout);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  stream.async_connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port), [&](beast::error_code ec) {
    if (ec) return;
    net::async_write(stream, net::buffer(bytes), [&](beast::error_code, std::size_t) {
      http::async_read(stream, buffer, parser, [&](beast::error_code read_ec, std::size_t) {
        if (read_ec) return;
        result.status = parser.get().result_int();
        result.connection = std::string(parser.get()[http::field::connection]);
        result.body = parser.get().body();
      });
    });
  });
  ioc.run();
  return result;
}

struct StalledWebSocket::Impl {
  net::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
};

StalledWebSocket::StalledWebSocket(std::uint16_t port) : impl_(std::make_unique<Impl>()) {
  auto& socket = impl_->ws.next_layer();
  socket.open(tcp::v4());
  socket.set_option(net::socket_base::receive_buffer_size(4096));
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  // A loopback handshake to our own server: synchronous is fine, the server answers at once.
  impl_->ws.handshake("127.0.0.1", "/ws");
}

StalledWebSocket::~StalledWebSocket() {
  beast::error_code ignored;
  impl_->ws.next_layer().close(ignored);
}

SilentListener::SilentListener() {
  fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 || ::listen(fd_, 16) != 0 ||
      ::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    throw std::runtime_error("SilentListener: cannot listen on loopback");
  }
  port_ = ntohs(address.sin_port);
}

SilentListener::~SilentListener() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace rheovane::rpc_testing
