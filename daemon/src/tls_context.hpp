#pragma once
// The daemon's TLS side ([server] tls_cert / tls_key): the server context the RPC sessions
// handshake with, loaded and checked once at start, and the watchdog's probe of a TLS listener.
#include <boost/asio/ssl/context.hpp>

#include <chrono>
#include <memory>
#include <string>

namespace rheovane::daemon {

// A server-side TLS context: the certificate chain and its private key, TLS 1.2 at least.
struct TlsContext {
  boost::asio::ssl::context ssl{boost::asio::ssl::context::tls_server};
};

// Loads `cert_file` (PEM, the server certificate first, then any intermediates) and `key_file`
// (PEM private key). Throws std::runtime_error naming the file that is missing, unreadable or
// not PEM, or saying that the key does not belong to the certificate, and what to do.
std::shared_ptr<TlsContext> load_tls_context(const std::string& cert_file, const std::string& key_file);

// True when a TLS server on address:port completes a handshake (no certificate check: the probe
// asks "does the I/O thread answer", not "is the certificate trusted") and answers an HTTP
// GET / within `timeout`. The systemd watchdog's probe when the daemon speaks TLS.
bool tls_server_answers(const std::string& address, unsigned port, std::chrono::milliseconds timeout);

}  // namespace rheovane::daemon
