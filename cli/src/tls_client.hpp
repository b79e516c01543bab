#pragma once
// The CLI's side of TLS (https:// and wss:// URLs): which certificates it trusts ($RHEOVANE_CAFILE,
// set by --cafile, else the system store), the check of the daemon's name, and a message that
// says what to do when the daemon's certificate is not trusted.
#include <boost/asio/ssl/context.hpp>
#include <boost/system/error_code.hpp>

#include <memory>
#include <string>

#include <openssl/ssl.h>

namespace rheovane::cli {

// https:// and wss:// URLs.
[[nodiscard]] bool is_tls_scheme(const std::string& scheme);

// A client context that verifies the daemon's certificate (TLS 1.2 at least). Throws
// ConnectionError when $RHEOVANE_CAFILE names a file that cannot be used.
std::shared_ptr<boost::asio::ssl::context> make_client_tls_context(const std::string& url);

// Before the handshake: asks for `host`'s certificate (SNI) and checks that the certificate is
// for `host` (a DNS name or an IP address). False when OpenSSL refuses either.
bool expect_host(SSL* ssl, const std::string& host);

// Why a handshake failed, with what to do: an untrusted or mismatched certificate names the
// reason OpenSSL gives and --cafile; anything else suggests the daemon may not speak TLS.
std::string tls_failure_text(SSL* ssl, const boost::system::error_code& ec, const std::string& url);

}  // namespace rheovane::cli
