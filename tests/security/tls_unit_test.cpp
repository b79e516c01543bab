// The daemon's TLS pieces without the daemon: the certificate/key checks of load_tls_context and
// the systemd watchdog's probes against a TLS and a plain RpcServer (the probe must say "alive"
// for the one the daemon runs, or systemd would kill a healthy https daemon).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "rheovane/daemon/rpc_server.hpp"
#include "rheovane/daemon/watchdog.hpp"
#include "tls_context.hpp"

namespace rheovane::daemon {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;
using std::chrono::seconds;

// A self-signed certificate and key made with the openssl tool, in a fresh temp dir.
struct SelfSigned {
  fs::path dir, cert, key;
  explicit SelfSigned(const std::string& name) {
    dir = fs::temp_directory_path() / ("rheovane-tls-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    cert = dir / "cert.pem";
    key = dir / "key.pem";
    const std::string command = "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout '" +
                                key.string() + "' -out '" + cert.string() +
                                "' -days 2 -subj /CN=127.0.0.1 >/dev/null 2>&1";
    if (std::system(command.c_str()) != 0) throw std::runtime_error("openssl req failed: " + command);
  }
  ~SelfSigned() { fs::remove_all(dir); }
};

std::string load_error(const std::string& cert, const std::string& key) {
  try {
    (void)load_tls_context(cert, key);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(TlsContext, ACertificateAndItsKeyLoad) {
  const SelfSigned pair("ok");
  EXPECT_NE(load_tls_context(pair.cert.string(), pair.key.string()), nullptr);
}

TEST(TlsContext, EachWrongFileIsNamedWithWhatIsWrong) {
  const SelfSigned one("one");
  const SelfSigned two("two");
  const auto missing = (one.dir / "missing.pem").string();
  EXPECT_THAT(load_error(missing, one.key.string()), HasSubstr("tls_cert = \"" + missing + "\": cannot read"));
  EXPECT_THAT(load_error(one.cert.string(), missing), HasSubstr("tls_key = \"" + missing + "\": cannot read"));
  EXPECT_THAT(load_error(one.key.string(), one.key.string()), HasSubstr("not a PEM certificate"));
  EXPECT_THAT(load_error(one.cert.string(), one.cert.string()), HasSubstr("not a PEM private key"));
  EXPECT_THAT(load_error(one.cert.string(), two.key.string()),
              HasSubstr("tls_key = \"" + two.key.string() + "\" does not belong to the certificate"));
}

TEST(TlsServer, TheWatchdogProbeMatchingTheServerSaysAliveTheOtherDoesNot) {
  const SelfSigned pair("probe");
  jsonrpc::Dispatcher dispatcher("tls-test", "0");
  ServerOptions options;
  options.port = 0;
  options.tls_cert = pair.cert.string();
  options.tls_key = pair.key.string();
  RpcServer tls_server(dispatcher, options);
  tls_server.start();
  EXPECT_TRUE(tls_server_answers("127.0.0.1", tls_server.port(), seconds(5)));
  EXPECT_FALSE(http_server_answers("127.0.0.1", tls_server.port(), seconds(2)));  // plain http gets nothing
  EXPECT_TRUE(tls_server_answers("127.0.0.1", tls_server.port(), seconds(5)));    // and it still serves

  ServerOptions plain;
  plain.port = 0;
  RpcServer plain_server(dispatcher, plain);
  plain_server.start();
  EXPECT_TRUE(http_server_answers("127.0.0.1", plain_server.port(), seconds(5)));
  EXPECT_FALSE(tls_server_answers("127.0.0.1", plain_server.port(), seconds(2)));
}

TEST(TlsServer, StartRefusesACertificateWithoutItsKey) {
  const SelfSigned pair("half");
  jsonrpc::Dispatcher dispatcher("tls-test", "0");
  ServerOptions options;
  options.port = 0;
  options.tls_cert = pair.cert.string();
  RpcServer server(dispatcher, options);
  try {
    server.start();
    FAIL() << "a certificate without its key started";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("tls_cert and tls_key go together"));
  }
}

}  // namespace
}  // namespace rheovane::daemon
