// TLS for the CLI's clients: the trust store, the host-name check and the failure messages.
#include "tls_client.hpp"

#include <boost/asio/ip/address.hpp>
#include <openssl/x509_vfy.h>

#include <cstdlib>
#include <fstream>

#include "rpc_client.hpp"

namespace rheovane::cli {

namespace ssl = boost::asio::ssl;

bool is_tls_scheme(const std::string& scheme) { return scheme == "https" || scheme == "wss"; }

std::shared_ptr<ssl::context> make_client_tls_context(const std::string& url) {
  auto ctx = std::make_shared<ssl::context>(ssl::context::tls_client);
  ::SSL_CTX_set_min_proto_version(ctx->native_handle(), TLS1_2_VERSION);
  ctx->set_verify_mode(ssl::verify_peer);
  const char* cafile = std::getenv("RHEOVANE_CAFILE");
  if (cafile == nullptr || *cafile == '\0') {
    ctx->set_default_verify_paths();
    return ctx;
  }
  if (!std::ifstream(cafile)) {
    throw ConnectionError(std::string("cannot read the CA file '") + cafile + "' (--cafile or RHEOVANE_CAFILE) to check " +
                          url + ": give the path of the certificate (PEM) that signed the daemon's");
  }
  boost::system::error_code ec;
  ctx->load_verify_file(cafile, ec);
  if (ec) {
    throw ConnectionError(std::string("the CA file '") + cafile + "' (--cafile or RHEOVANE_CAFILE) holds no PEM certificate (" +
                          ec.message() + "): give the certificate (PEM) that signed the daemon's");
  }
  return ctx;
}

bool expect_host(SSL* ssl, const std::string& host) {
  X509_VERIFY_PARAM* param = ::SSL_get0_param(ssl);
  boost::system::error_code ec;
  (void)boost::asio::ip::make_address(host, ec);
  if (!ec) return ::X509_VERIFY_PARAM_set1_ip_asc(param, host.c_str()) == 1;  // an IP: no SNI
  ::X509_VERIFY_PARAM_set_hostflags(param, X509_CHECK_FLAG_NO_PARTIAL_WILDCARDS);
  return ::X509_VERIFY_PARAM_set1_host(param, host.c_str(), host.size()) == 1 &&
         ::SSL_set_tlsext_host_name(ssl, host.c_str()) == 1;
}

std::string tls_failure_text(SSL* ssl, const boost::system::error_code& ec, const std::string& url) {
  const long verify = ::SSL_get_verify_result(ssl);
  if (verify != X509_V_OK) {
    return "the TLS certificate of rheovaned at " + url + " is not trusted (" + ::X509_verify_cert_error_string(verify) +
           "): if the daemon uses its own (self-signed) certificate, pass --cafile CERT.pem or set RHEOVANE_CAFILE to "
           "that certificate; check that the URL's host is the name or address the certificate was made for";
  }
  return "the TLS handshake with rheovaned at " + url + " failed (" + ec.message() +
         "): does the daemon speak TLS ([server] tls_cert)? if not, use an http:// URL";
}

}  // namespace rheovane::cli
