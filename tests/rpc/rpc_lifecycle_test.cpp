// Binding, ephemeral ports, bind errors, and stop(): idempotent and prompt with clients connected.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "rpc_client.hpp"
#include "rpc_test_support.hpp"
#include "ws_client.hpp"

namespace rheovane::rpc_testing {
namespace {

using ::testing::HasSubstr;
using clock = std::chrono::steady_clock;

TEST(RpcLifecycle, PortZeroBindsAnEphemeralPort) {
  TestServer s;
  EXPECT_NE(s.port(), 0);
  EXPECT_NE(s.port(), 7410);
}

TEST(RpcLifecycle, PortInUseThrowsNamingTheAddressAndTheFix) {
  TestServer first;
  const auto dispatcher = make_dispatcher();
  daemon::ServerOptions options;
  options.port = first.port();
  daemon::RpcServer second(dispatcher, options);
  try {
    second.start();
    FAIL() << "second bind succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("127.0.0.1:" + std::to_string(first.port())));
    EXPECT_THAT(e.what(), HasSubstr("--port"));
  }
  cli::RpcClient client(first.url(), 5s);
  EXPECT_EQ(client.call("echo", json{{"first", "unharmed"}}).at("first"), "unharmed");
}

TEST(RpcLifecycle, BadAddressThrowsNamingIt) {
  const auto dispatcher = make_dispatcher();
  daemon::ServerOptions options;
  options.address = "not-an-address";
  options.port = 0;
  daemon::RpcServer server(dispatcher, options);
  try {
    server.start();
    FAIL() << "bind to a bad address succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("not-an-address"));
  }
}

TEST(RpcLifecycle, StopIsIdempotentAndSafeBeforeStart) {
  const auto dispatcher = make_dispatcher();
  daemon::ServerOptions options;
  options.port = 0;
  {
    daemon::RpcServer never_started(dispatcher, options);
    never_started.stop();
    never_started.stop();
  }
  daemon::RpcServer server(dispatcher, options);
  server.start();
  server.stop();
  server.stop();
  EXPECT_THROW(server.start(), std::logic_error);
}

TEST(RpcLifecycle, StopWithClientsConnectedReturnsPromptly) {
  auto s = std::make_unique<TestServer>();
  const auto url = s->url();
  cli::RpcClient http(url, 2s);
  EXPECT_EQ(http.call("echo", json{{"a", 1}}).at("a"), 1);  // leaves a kept-alive connection open
  cli::WsClient ws(url, 2s);
  StalledWebSocket stalled(s->port());
  ASSERT_TRUE(eventually([&] { return s->server.sessions() == 2; }));
  const auto payload = jsonrpc::make_notification("spectrum", json{{"bins", std::string(64 * 1024, 'p')}});
  for (int i = 0; i < 200; ++i) s->server.broadcast(payload);  // the stalled session's writes now hang

  const auto start = clock::now();
  s->server.stop();
  EXPECT_LT(clock::now() - start, 3s);
  EXPECT_EQ(s->server.sessions(), 0U);

  // The WebSocket client is told (close frame or reset) rather than left hanging.
  EXPECT_THROW(
      {
        while (ws.read(2s)) {
        }
        throw std::runtime_error("the session stayed open after stop()");
      },
      cli::ConnectionError);
  EXPECT_THROW(http.call("echo"), cli::ConnectionError);
  s.reset();  // destructor after stop(): nothing left to do, must not hang
}

TEST(RpcLifecycle, StopFromAHandlerIsRefusedInsteadOfDeadlocking) {
  jsonrpc::Dispatcher dispatcher("t", "1");
  daemon::RpcServer* server_ptr = nullptr;
  dispatcher.add("shutdown", [&](const json&, const jsonrpc::CallContext&) {
    server_ptr->stop();
    return json(true);
  });
  daemon::ServerOptions options;
  options.port = 0;
  daemon::RpcServer server(dispatcher, options);
  server_ptr = &server;
  server.start();
  cli::RpcClient client("http://127.0.0.1:" + std::to_string(server.port()), 2s);
  try {
    client.call("shutdown");
    FAIL() << "stop() from a handler returned";
  } catch (const cli::RpcCallError& e) {
    EXPECT_EQ(e.code(), jsonrpc::code::internal_error);
    EXPECT_THAT(e.what(), HasSubstr("own I/O threads"));
  }
}

TEST(RpcLifecycle, DestructorStopsARunningServer) {
  std::uint16_t port = 0;
  const auto start = clock::now();
  {
    TestServer s;
    port = s.port();
    cli::WsClient ws(s.url(), 2s);
  }
  EXPECT_LT(clock::now() - start, 3s);
  cli::RpcClient client("http://127.0.0.1:" + std::to_string(port), 1s);
  EXPECT_THROW(client.call("echo"), cli::ConnectionError);
}

}  // namespace
}  // namespace rheovane::rpc_testing
