// The two inputs that took the daemon down (issue 11), once through a real RpcServer on a
// loopback port: 100 000 nested '[' in a parameter (SIGSEGV before) and 1e400 (the connection
// closed with no reply before). Each must get an HTTP 200 with the JSON-RPC error, and the
// server must answer the next request.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "rpc_test_support.hpp"

namespace rheovane::rpc_testing {
namespace {

using ::testing::HasSubstr;

json post(const TestServer& s, const std::string& body) {
  const RawResponse r = http_request(s.port(), "POST", "/rpc", "application/json", body);
  EXPECT_EQ(r.status, 200u) << r.body.substr(0, 200);
  return json::parse(r.body, nullptr, false);
}

void expect_alive(const TestServer& s) {
  const json r = post(s, R"({"jsonrpc":"2.0","id":9,"method":"add","params":{"a":2,"b":3}})");
  EXPECT_EQ(r.value("result", 0.0), 5.0) << r;
}

TEST(RpcHostileInput, DeepNestingInAParameterGetsAnErrorOverHttpAndTheServerLives) {
  TestServer s;
  const json r = post(s, R"({"jsonrpc":"2.0","id":1,"method":"add","params":{"a":)" + std::string(100000, '[') +
                             std::string(100000, ']') + R"(,"b":1}})");
  ASSERT_TRUE(r.is_object()) << r;
  EXPECT_EQ(r["error"]["code"], jsonrpc::code::invalid_request);
  EXPECT_THAT(r["error"]["message"].get<std::string>(), HasSubstr("rpc_max_depth"));
  expect_alive(s);
}

TEST(RpcHostileInput, AnOutOfRangeNumberGetsAParseErrorOverHttpAndTheServerLives) {
  TestServer s;
  const json r = post(s, R"({"jsonrpc":"2.0","id":1,"method":"add","params":{"a":1e400,"b":1}})");
  ASSERT_TRUE(r.is_object()) << r;
  EXPECT_EQ(r["error"]["code"], jsonrpc::code::parse_error);
  EXPECT_THAT(r["error"]["message"].get<std::string>(), HasSubstr("1e400"));
  expect_alive(s);
}

}  // namespace
}  // namespace rheovane::rpc_testing
