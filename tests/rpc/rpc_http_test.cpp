// JSON-RPC over HTTP against a real RpcServer on a loopback ephemeral port.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>
#include <vector>

#include "rpc_client.hpp"
#include "rpc_test_support.hpp"

namespace rheovane::rpc_testing {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

TEST(RpcHttp, ClientCallsAMethodAndGetsItsResult) {
  TestServer s;
  cli::RpcClient client(s.url(), 5s);
  EXPECT_EQ(client.call("echo", json{{"x", 1}}), json::parse(R"({"x":1})"));
  EXPECT_DOUBLE_EQ(client.call("add", json{{"a", 2}, {"b", 3.5}}).get<double>(), 5.5);
}

TEST(RpcHttp, HandlersSeeTheHttpTransportAndThePeer) {
  TestServer s;
  cli::RpcClient client(s.url(), 5s);
  const auto who = client.call("who");
  EXPECT_EQ(who.at("transport"), "http");
  EXPECT_THAT(who.at("peer").get<std::string>(), StartsWith("127.0.0.1:"));
}

TEST(RpcHttp, JsonRpcErrorsBecomeRpcCallErrorWithCodeMessageAndData) {
  TestServer s;
  cli::RpcClient client(s.url(), 5s);
  try {
    client.call("busy");
    FAIL() << "no RpcCallError";
  } catch (const cli::RpcCallError& e) {
    EXPECT_EQ(e.code(), jsonrpc::code::busy);
    EXPECT_STREQ(e.what(), "a sweep is already running");
    EXPECT_EQ(e.data(), json::parse(R"({"run":3})"));
  }
  try {
    client.call("add", json{{"a", 1}});
    FAIL() << "no RpcCallError";
  } catch (const cli::RpcCallError& e) {
    EXPECT_EQ(e.code(), jsonrpc::code::invalid_params);
    EXPECT_THAT(e.what(), HasSubstr("'b'"));
  }
  EXPECT_THROW(client.call("no.such"), cli::RpcCallError);
}

TEST(RpcHttp, ManySequentialCallsShareOneKeptAliveConnection) {
  TestServer s;
  cli::RpcClient client(s.url(), 5s);
  std::set<std::string> peers;
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(client.call("echo", json{{"i", i}}).at("i"), i);
    peers.insert(client.call("who").at("peer").get<std::string>());
  }
  EXPECT_EQ(peers.size(), 1U) << "every call came from the same client port: the connection was reused";
}

TEST(RpcHttp, MalformedJsonGetsAParseErrorResponse) {
  TestServer s;
  const auto r = http_request(s.port(), "POST", "/rpc", "application/json", R"({"jsonrpc":"2.0","method":)");
  ASSERT_EQ(r.status, 200U);
  EXPECT_EQ(r.content_type, "application/json");
  const auto body = json::parse(r.body);
  EXPECT_EQ(body.at("error").at("code"), jsonrpc::code::parse_error);
  EXPECT_TRUE(body.at("id").is_null());
}

TEST(RpcHttp, NotificationGets204AndNoBody) {
  TestServer s;
  const auto r = http_request(s.port(), "POST", "/rpc", "application/json", R"({"jsonrpc":"2.0","method":"echo"})");
  EXPECT_EQ(r.status, 204U);
  EXPECT_TRUE(r.body.empty());
}

TEST(RpcHttp, BatchOverHttp) {
  TestServer s;
  const auto r = http_request(s.port(), "POST", "/rpc", "application/json",
                              R"([{"jsonrpc":"2.0","method":"echo","params":[1],"id":1},{"jsonrpc":"2.0","method":"echo"}])");
  ASSERT_EQ(r.status, 200U);
  EXPECT_EQ(json::parse(r.body).size(), 1U);
}

TEST(RpcHttp, WrongPathsAndMethodsGetClearStatuses) {
  TestServer s;
  const auto get_rpc = http_request(s.port(), "GET", "/rpc", "", "");
  EXPECT_EQ(get_rpc.status, 405U);
  EXPECT_EQ(get_rpc.allow, "POST");
  const auto missing = http_request(s.port(), "GET", "/nope", "", "");
  EXPECT_EQ(missing.status, 404U);
  EXPECT_THAT(missing.body, HasSubstr("POST /rpc"));
  const auto index = http_request(s.port(), "GET", "/", "", "");
  EXPECT_EQ(index.status, 200U);
  EXPECT_THAT(index.body, HasSubstr("/rpc"));
  EXPECT_EQ(http_request(s.port(), "POST", "/rpc", "text/plain", "{}").status, 415U);
}

TEST(RpcHttp, OversizeBodyIs413AndTheServerKeepsServing) {
  daemon::ServerOptions options;
  options.body_limit = 64 * 1024;
  TestServer s(options);
  const std::string big = R"({"jsonrpc":"2.0","method":"echo","params":{"pad":")" + std::string(1 << 20, 'x') + R"("},"id":1})";
  const auto r = http_request(s.port(), "POST", "/rpc", "application/json", big);
  EXPECT_EQ(r.status, 413U);
  EXPECT_THAT(r.body, HasSubstr("65536 bytes"));
  EXPECT_EQ(r.connection, "close");
  cli::RpcClient client(s.url(), 5s);
  EXPECT_EQ(client.call("echo", json{{"after", true}}).at("after"), true);
}

TEST(RpcHttp, ExpectContinueGetsAGoAheadBeforeTheBody) {
  TestServer s;
  const auto r = raw_http(s.port(),
                          "POST /rpc HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                          "Content-Length: 40\r\nExpect: 100-continue\r\n\r\n",
                          2s);
  EXPECT_EQ(r.status, 100U);
}

TEST(RpcHttp, GarbageInsteadOfHttpGets400OrAClose) {
  TestServer s;
  const auto r = raw_http(s.port(), "THIS IS NOT HTTP\r\n\r\n");
  EXPECT_EQ(r.status, 400U);
  EXPECT_EQ(r.connection, "close");
  cli::RpcClient client(s.url(), 5s);
  EXPECT_EQ(client.call("echo", json{{"ok", 1}}).at("ok"), 1);
}

TEST(RpcHttp, ConcurrentClientsAreAllAnswered) {
  daemon::ServerOptions options;
  options.threads = 2;
  TestServer s(options);
  std::atomic<int> correct{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      cli::RpcClient client(s.url(), 5s);
      for (int i = 0; i < 25; ++i) {
        if (client.call("add", json{{"a", t}, {"b", i}}).get<double>() == t + i) ++correct;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(correct.load(), 100);
}

}  // namespace
}  // namespace rheovane::rpc_testing

namespace rheovane::rpc_testing {

// [server] rate_per_s / rate_burst: a connection gets its burst, then HTTP 429 (no test held
// this before; the deliberate fault rate_limit_never_refuses survived the whole suite).
TEST(RpcHttp, RequestsBeyondTheBurstAreRefusedWith429) {
  daemon::ServerOptions options;
  options.rate_per_s = 0.01;  // no refill within the test
  options.rate_burst = 3;
  TestServer s(options);
  cli::RpcClient client(s.url(), 5s);
  int answered = 0;
  std::string refused;
  for (int i = 0; i < 6 && refused.empty(); ++i) {
    try {
      EXPECT_EQ(client.call("echo", json{{"i", i}}).at("i"), i);
      ++answered;
    } catch (const std::exception& e) {
      refused = e.what();
    }
  }
  EXPECT_EQ(answered, 3);
  EXPECT_NE(refused.find("429"), std::string::npos) << refused;
}

}  // namespace rheovane::rpc_testing
