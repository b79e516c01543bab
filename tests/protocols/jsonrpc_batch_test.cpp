// Batches per JSON-RPC 2.0 section 6, including the spec's own examples.
#include <gtest/gtest.h>

#include "jsonrpc_test_support.hpp"

namespace rheovane::jsonrpc::testing {
namespace {

TEST(JsonRpcBatch, EmptyArrayIsOneInvalidRequestError) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, "[]");
  ASSERT_TRUE(r.is_object()) << "an empty batch gets a single error, not an array: " << r;
  expect_error(r, code::invalid_request, nullptr);
}

TEST(JsonRpcBatch, EachInvalidEntryGetsItsOwnError) {
  const auto d = make_test_dispatcher();
  for (const auto* batch : {"[1]", "[1,2,3]"}) {
    SCOPED_TRACE(batch);
    const auto r = reply_to(d, batch);
    ASSERT_TRUE(r.is_array());
    EXPECT_EQ(r.size(), json::parse(batch).size());
    for (const auto& e : r) expect_error(e, code::invalid_request, nullptr);
  }
}

TEST(JsonRpcBatch, MixedBatchAnswersRequestsInOrderAndSkipsNotifications) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"([
    {"jsonrpc":"2.0","method":"echo","params":[1,2,4],"id":"1"},
    {"jsonrpc":"2.0","method":"echo","params":[7]},
    {"jsonrpc":"2.0","method":"shake","params":{"amplitude_mm":0.1},"id":"2"},
    {"foo":"boo"},
    {"jsonrpc":"2.0","method":"foo.get","params":{"name":"myself"},"id":"5"},
    {"jsonrpc":"2.0","method":"explode","id":"9"}
  ])");
  ASSERT_TRUE(r.is_array());
  ASSERT_EQ(r.size(), 5U) << r;
  EXPECT_EQ(r[0].at("id"), "1");
  EXPECT_EQ(r[0].at("result"), json::array({1, 2, 4}));
  EXPECT_EQ(r[1].at("id"), "2");
  EXPECT_DOUBLE_EQ(r[1].at("result").at("amplitude_mm").get<double>(), 0.1);
  expect_error(r[2], code::invalid_request, nullptr);
  expect_error(r[3], code::method_not_found, "5");
  expect_error(r[4], code::internal_error, "9");
}

TEST(JsonRpcBatch, BatchOfNotificationsOnlyGetsNoReply) {
  const auto d = make_test_dispatcher();
  EXPECT_FALSE(d.handle(R"([{"jsonrpc":"2.0","method":"echo","params":[1]},{"jsonrpc":"2.0","method":"nope"}])"));
}

TEST(JsonRpcBatch, InvalidJsonBatchIsOneParseError) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"([{"jsonrpc":"2.0","method":"echo","id":"1"},{"jsonrpc":"2.0","method")");
  expect_error(r, code::parse_error, nullptr);
}

TEST(JsonRpcBatch, NestedArraysAreInvalidEntries) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"([[{"jsonrpc":"2.0","method":"echo","id":1}]])");
  ASSERT_TRUE(r.is_array());
  ASSERT_EQ(r.size(), 1U);
  expect_error(r[0], code::invalid_request, nullptr);
}

}  // namespace
}  // namespace rheovane::jsonrpc::testing
