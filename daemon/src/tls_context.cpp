// Loading the daemon's certificate and key with clear errors, and the TLS watchdog probe.
#include "tls_context.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <fmt/format.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <fstream>
#include <stdexcept>

namespace rheovane::daemon {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
namespace ssl = net::ssl;
using tcp = net::ip::tcp;

void require_readable(const std::string& file, const char* what, const char* key) {
  if (file.empty()) throw std::runtime_error(fmt::format("[server] {} is empty: give the path of the {}", key, what));
  std::ifstream in(file);
  if (!in) {
    throw std::runtime_error(fmt::format("[server] {} = \"{}\": cannot read the {} (missing, or not readable by this "
                                         "user): check the path and its permissions",
                                         key, file, what));
  }
}

}  // namespace

std::shared_ptr<TlsContext> load_tls_context(const std::string& cert_file, const std::string& key_file) {
  require_readable(cert_file, "certificate (PEM)", "tls_cert");
  require_readable(key_file, "private key (PEM)", "tls_key");
  auto context = std::make_shared<TlsContext>();
  auto& ctx = context->ssl;
  ctx.set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                  ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
  ::SSL_CTX_set_min_proto_version(ctx.native_handle(), TLS1_2_VERSION);
  boost::system::error_code ec;
  ctx.use_certificate_chain_file(cert_file, ec);
  if (ec) {
    throw std::runtime_error(fmt::format("[server] tls_cert = \"{}\": not a PEM certificate ({}): give the server "
                                         "certificate in PEM form (-----BEGIN CERTIFICATE-----)",
                                         cert_file, ec.message()));
  }
  ctx.use_private_key_file(key_file, ssl::context::pem, ec);
  const bool mismatch = ec && ec.category() == net::error::get_ssl_category() &&
                        ERR_GET_REASON(static_cast<unsigned long>(ec.value())) == X509_R_KEY_VALUES_MISMATCH;
  if (mismatch || (!ec && ::SSL_CTX_check_private_key(ctx.native_handle()) != 1)) {
    throw std::runtime_error(fmt::format("[server] tls_key = \"{}\" does not belong to the certificate in tls_cert = "
                                         "\"{}\": give the key the certificate was made for",
                                         key_file, cert_file));
  }
  if (ec) {
    throw std::runtime_error(fmt::format("[server] tls_key = \"{}\": not a PEM private key, or one protected by a "
                                         "passphrase ({}): give an unencrypted PEM key (-----BEGIN PRIVATE KEY-----)",
                                         key_file, ec.message()));
  }
  return context;
}

bool tls_server_answers(const std::string& address, unsigned port, std::chrono::milliseconds timeout) {
  net::io_context ioc;
  ssl::context ctx(ssl::context::tls_client);
  ctx.set_verify_mode(ssl::verify_none);
  beast::ssl_stream<beast::tcp_stream> stream(ioc, ctx);
  const std::string host = (address.empty() || address == "0.0.0.0") ? "127.0.0.1" : address;
  boost::system::error_code ec;
  const auto ip = net::ip::make_address(host, ec);
  if (ec) return false;
  bool ok = false;
  auto& tcp_layer = beast::get_lowest_layer(stream);
  tcp_layer.expires_after(timeout);
  auto request = std::make_shared<http::request<http::empty_body>>(http::verb::get, "/", 11);
  request->set(http::field::host, host);
  request->keep_alive(false);
  auto response = std::make_shared<http::response<http::string_body>>();
  beast::flat_buffer buffer;
  tcp_layer.async_connect(tcp::endpoint(ip, static_cast<std::uint16_t>(port)), [&](beast::error_code e) {
    if (e) return;
    stream.async_handshake(ssl::stream_base::client, [&](beast::error_code e2) {
      if (e2) return;
      http::async_write(stream, *request, [&](beast::error_code e3, std::size_t) {
        if (e3) return;
        http::async_read(stream, buffer, *response, [&](beast::error_code e4, std::size_t) { ok = !e4; });
      });
    });
  });
  ioc.run();  // the stream's expiry bounds every step
  tcp_layer.close();
  return ok;
}

}  // namespace rheovane::daemon
