// The CLI client's failure modes: unreachable daemon, silent daemon, wrong path, URL parsing,
// and reconnecting after the daemon closed an idle kept-alive connection.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "rpc_client.hpp"
#include "rpc_test_support.hpp"
#include "ws_client.hpp"

namespace rheovane::rpc_testing {
namespace {

using ::testing::HasSubstr;
using clock = std::chrono::steady_clock;

std::uint16_t a_closed_port() {
  TestServer s;
  const auto port = s.port();
  s.server.stop();
  return port;
}

// Opens a connection to 127.0.0.1:port, sends nothing, and waits (up to `limit`) for the server
// to close it: true when it did.
bool server_closes_an_idle_connection(std::uint16_t port, std::chrono::milliseconds limit) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return false;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bool closed = false;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(limit.count())) == 1) {
      char c = 0;
      closed = ::recv(fd, &c, 1, 0) <= 0;
    }
  }
  ::close(fd);
  return closed;
}

TEST(RpcClient, RefusedConnectionSaysHowToStartTheDaemon) {
  const auto url = "http://127.0.0.1:" + std::to_string(a_closed_port());
  cli::RpcClient client(url, 2s);
  try {
    client.call("status");
    FAIL() << "call to a closed port succeeded";
  } catch (const cli::ConnectionError& e) {
    EXPECT_EQ(std::string(e.what()), "cannot reach rheovaned at " + url +
                                         " (connection refused): is the daemon running? start it with "
                                         "'rheovaned --emulate scenes/surrogate-steel.toml'");
  }
  EXPECT_THROW(cli::WsClient(url, 2s), cli::ConnectionError);
}

TEST(RpcClient, SilentDaemonTimesOutWithinTheDeadline) {
  SilentListener silent;
  cli::RpcClient client("http://127.0.0.1:" + std::to_string(silent.port()), 300ms);
  const auto start = clock::now();
  try {
    client.call("status");
    FAIL() << "a silent daemon answered";
  } catch (const cli::ConnectionError& e) {
    EXPECT_THAT(e.what(), HasSubstr("did not answer 'status' within 300 ms"));
  }
  EXPECT_LT(clock::now() - start, 2s);
}

TEST(RpcClient, HttpErrorStatusIsAProtocolError) {
  TestServer s;
  cli::RpcClient client(s.url() + "/not-rpc", 2s);
  try {
    client.call("echo");
    FAIL() << "a 404 was taken for a result";
  } catch (const cli::ProtocolError& e) {
    EXPECT_THAT(e.what(), HasSubstr("HTTP 404"));
  }
}

TEST(RpcClient, ReconnectsAfterTheDaemonClosedAnIdleConnection) {
  daemon::ServerOptions options;
  options.timeout_s = 1;
  TestServer s(options);
  cli::RpcClient client(s.url(), 2s);
  EXPECT_EQ(client.call("echo", json{{"n", 1}}).at("n"), 1);
  // The event itself: a probe connection opened after the client's last request reaches the
  // same idle timeout later than the client's, so once the server has closed the probe it has
  // closed the client's kept-alive connection too.
  ASSERT_TRUE(server_closes_an_idle_connection(s.port(), 10s)) << "the server never closed an idle connection";
  EXPECT_EQ(client.call("echo", json{{"n", 2}}).at("n"), 2);
}

TEST(RpcClient, NotifyExpectsNoReply) {
  TestServer s;
  cli::RpcClient client(s.url(), 2s);
  EXPECT_NO_THROW(client.notify("echo", json{{"fire", "and forget"}}));
  EXPECT_EQ(client.call("echo", json{{"after", 1}}).at("after"), 1);
}

TEST(DaemonUrl, ParsesTheFormsTheCliAccepts) {
  auto u = cli::parse_daemon_url("http://127.0.0.1:7410");
  EXPECT_EQ(u.host, "127.0.0.1");
  EXPECT_EQ(u.port, 7410);
  EXPECT_EQ(u.path, "");
  u = cli::parse_daemon_url("localhost:8000/rpc");
  EXPECT_EQ(u.scheme, "http");
  EXPECT_EQ(u.host, "localhost");
  EXPECT_EQ(u.port, 8000);
  EXPECT_EQ(u.path, "/rpc");
  u = cli::parse_daemon_url("ws://[::1]:9000/ws");
  EXPECT_EQ(u.scheme, "ws");
  EXPECT_EQ(u.host, "::1");
  EXPECT_EQ(u.port, 9000);
  EXPECT_EQ(cli::parse_daemon_url("127.0.0.1").port, 7410);
  EXPECT_THROW(cli::parse_daemon_url("ftp://x:1"), std::invalid_argument);
  EXPECT_THROW(cli::parse_daemon_url("http://:7410"), std::invalid_argument);
  EXPECT_THROW(cli::parse_daemon_url("http://127.0.0.1:99999"), std::invalid_argument);
  EXPECT_THROW(cli::parse_daemon_url("http://127.0.0.1:port"), std::invalid_argument);
}

}  // namespace
}  // namespace rheovane::rpc_testing
