// Issue 11's hostile inputs through the Dispatcher: deep nesting (100 000 '[' in a parameter,
// 400 000 as params), 1e400, oversize batches and replies, unknown parameters. Each must get
// the JSON-RPC error that names the limit or the parameter, and the dispatcher must keep serving.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "jsonrpc_test_support.hpp"
#include "rheovane/keys/closest.hpp"

namespace rheovane::jsonrpc::testing {
namespace {

using ::testing::HasSubstr;

std::string message_of(const json& r) { return r.at("error").at("message").get<std::string>(); }

std::string nested(std::size_t depth, const std::string& inner = "") {
  return std::string(depth, '[') + inner + std::string(depth, ']');
}

void expect_still_serving(const Dispatcher& d) {
  const json r = reply_to(d, R"({"jsonrpc":"2.0","id":2,"method":"shake","params":{"amplitude_mm":0.05}})");
  EXPECT_DOUBLE_EQ(r.at("result").at("amplitude_mm").get<double>(), 0.05) << r;
}

TEST(JsonRpcLimits, HundredThousandNestedBracketsInAParameterAreRefusedNamingTheLimit) {
  const Dispatcher d = make_test_dispatcher();
  const json r = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"shake","params":{"amplitude_mm":)" + nested(100000) + "}}");
  expect_error(r, code::invalid_request, nullptr);
  EXPECT_THAT(message_of(r), HasSubstr("nested deeper than 64 levels"));
  EXPECT_THAT(message_of(r), HasSubstr("rpc_max_depth"));
  EXPECT_EQ(r.at("error").at("data").at("limit"), "rpc_max_depth");
  expect_still_serving(d);
}

TEST(JsonRpcLimits, FourHundredThousandNestedBracketsAsParamsAreRefused) {
  const Dispatcher d = make_test_dispatcher();
  // Unclosed, as in the report: the pre-scan refuses it before the parser sees the end.
  const json r = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"shake","params":)" + std::string(400000, '['));
  expect_error(r, code::invalid_request, nullptr);
  EXPECT_THAT(message_of(r), HasSubstr("rpc_max_depth"));
  const json objects = reply_to(d, std::string(400000, '{'));
  expect_error(objects, code::invalid_request, nullptr);
  expect_still_serving(d);
}

TEST(JsonRpcLimits, DepthAtTheLimitIsServedOneMoreIsNot) {
  Dispatcher d = make_test_dispatcher();
  d.set_limits({.max_depth = 10});
  // Request object (1) + params (2) + 8 arrays = 10 levels.
  const json ok = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"echo","params":)" + nested(9, "7") + "}");
  EXPECT_EQ(ok.at("result"), json::parse(nested(9, "7"))) << ok;
  const json refused = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"echo","params":)" + nested(10, "7") + "}");
  expect_error(refused, code::invalid_request, nullptr);
  EXPECT_THAT(message_of(refused), HasSubstr("deeper than 10 levels"));
}

TEST(JsonRpcLimits, BracketsInsideStringsAndEscapesDoNotCount) {
  Dispatcher d = make_test_dispatcher();
  d.set_limits({.max_depth = 8});
  const std::string text = std::string(5000, '[') + R"(\"{{{{ \\)" + std::string(5000, '{');
  const json request = make_request("echo", json{{"note", text}}, 3);
  const json r = reply_to(d, request.dump());
  ASSERT_TRUE(r.contains("result")) << r.dump().substr(0, 300);
  EXPECT_EQ(r.at("result").at("note"), text);
}

TEST(JsonRpcLimits, OutOfRangeNumbersGetAParseErrorNotAnException) {
  const Dispatcher d = make_test_dispatcher();
  for (const std::string number : {"1e400", "-1e400", "123e99999"}) {
    std::optional<std::string> text;
    ASSERT_NO_THROW(text = d.handle(R"({"jsonrpc":"2.0","id":1,"method":"shake","params":{"amplitude_mm":)" + number + "}}"))
        << number;
    ASSERT_TRUE(text) << number;
    const json r = json::parse(*text);
    expect_error(r, code::parse_error, nullptr);
    EXPECT_THAT(message_of(r), HasSubstr("cannot represent")) << r;
    EXPECT_THAT(message_of(r), HasSubstr(number)) << r;
  }
  // Inside a batch too: the whole body is refused, nothing half-run.
  const json batch = reply_to(d, R"([{"jsonrpc":"2.0","id":1,"method":"shake","params":{"amplitude_mm":1e400}}])");
  expect_error(batch, code::parse_error, nullptr);
  expect_still_serving(d);
}

TEST(JsonRpcLimits, ABatchAboveTheLimitIsRefusedWholeNamingTheLimit) {
  Dispatcher d = make_test_dispatcher();
  const auto batch_of = [](std::size_t n) {
    json batch = json::array();
    for (std::size_t i = 0; i < n; ++i) batch.push_back(make_request("shake", json{{"amplitude_mm", 0.01}}, i));
    return batch.dump();
  };
  const json over = reply_to(d, batch_of(10001));  // the default limit is 10 000
  expect_error(over, code::invalid_request, nullptr);
  EXPECT_THAT(message_of(over), HasSubstr("batch of 10001 requests"));
  EXPECT_THAT(message_of(over), HasSubstr("rpc_max_batch"));
  d.set_limits({.max_batch = 5});
  EXPECT_EQ(reply_to(d, batch_of(5)).size(), 5u);
  expect_error(reply_to(d, batch_of(6)), code::invalid_request, nullptr);
}

TEST(JsonRpcLimits, AReplyAboveTheLimitBecomesOneErrorWithTheRequestsId) {
  Dispatcher d = make_test_dispatcher();
  d.set_limits({.max_reply_bytes = 4096});
  const json small = reply_to(d, make_request("echo", json{{"s", std::string(1000, 'x')}}, 5).dump());
  EXPECT_TRUE(small.contains("result"));
  const json big = reply_to(d, make_request("echo", json{{"s", std::string(5000, 'x')}}, 5).dump());
  expect_error(big, code::invalid_request, 5);
  EXPECT_THAT(message_of(big), HasSubstr("above the limit of 4096"));
  EXPECT_THAT(message_of(big), HasSubstr("rpc_max_reply_bytes"));
}

TEST(JsonRpcStrictParams, AnUnknownParameterIsRefusedWithTheNameItProbablyMeant) {
  const Dispatcher d = make_test_dispatcher();
  const json r = reply_to(d, R"({"jsonrpc":"2.0","id":4,"method":"shake","params":{"amplitude_mn":0.05}})");
  expect_error(r, code::invalid_params, 4);
  EXPECT_THAT(message_of(r), HasSubstr("unknown parameter 'amplitude_mn'"));
  EXPECT_THAT(message_of(r), HasSubstr("did you mean 'amplitude_mm'?"));
  EXPECT_EQ(r.at("error").at("data").at("parameter"), "amplitude_mn");
  // A known parameter next to an unknown one does not make the call go through.
  const json mixed = reply_to(d, R"({"jsonrpc":"2.0","id":4,"method":"shake","params":{"amplitude_mm":0.05,"x":1}})");
  expect_error(mixed, code::invalid_params, 4);
  EXPECT_THAT(message_of(mixed), HasSubstr("its parameters are 'amplitude_mm'"));
}

TEST(JsonRpcStrictParams, MethodsWithoutParametersSaySoAndPositionalParamsAreRefused) {
  const Dispatcher d = make_test_dispatcher();
  const json none = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"who","params":{"verbose":true}})");
  expect_error(none, code::invalid_params, 1);
  EXPECT_THAT(message_of(none), HasSubstr("'who': it takes no parameters"));
  const json discover = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"rpc.discover","params":{"x":1}})");
  expect_error(discover, code::invalid_params, 1);
  const json positional = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"shake","params":[0.05]})");
  expect_error(positional, code::invalid_params, 1);
  EXPECT_THAT(message_of(positional), HasSubstr("named parameters"));
  // Empty params of either kind are no parameters at all.
  EXPECT_TRUE(reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"who","params":[]})").contains("result"));
  EXPECT_TRUE(reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"who","params":{}})").contains("result"));
}

TEST(JsonRpcStrictParams, OpenMethodsTakeAnythingAndNotificationsStayUnanswered) {
  const Dispatcher d = make_test_dispatcher();
  const json r = reply_to(d, R"({"jsonrpc":"2.0","id":1,"method":"echo","params":{"whatever":[1,2]}})");
  EXPECT_EQ(r.at("result"), json::parse(R"({"whatever":[1,2]})"));
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"shake","params":{"amplitude_mn":0.05}})"));
}

TEST(JsonRpcStrictParams, AHugeUnknownKeyIsQuotedShortAndAnsweredFast) {
  const Dispatcher d = make_test_dispatcher();
  const std::string key(500000, 'k');
  const json r = reply_to(d, make_request("shake", json{{key, 1}}, 1).dump());
  expect_error(r, code::invalid_params, 1);
  EXPECT_LT(message_of(r).size(), 300u);
  EXPECT_THAT(message_of(r), HasSubstr("..."));
}

TEST(Keys, ClosestNameIsATypoAwayOrNothing) {
  const std::vector<std::string> known = {"dwell_s", "settle_s", "start_hz", "stop_hz", "step_hz"};
  EXPECT_EQ(keys::closest("dwel_s", known), "dwell_s");
  EXPECT_EQ(keys::closest("dwlel_s", known), "dwell_s");  // a swap is one edit
  EXPECT_EQ(keys::closest("strat_hz", known), "start_hz");
  EXPECT_EQ(keys::closest("amplitude", known), std::nullopt);
  EXPECT_EQ(keys::closest("", known), std::nullopt);
  EXPECT_EQ(keys::edit_distance("max_frequncy_hz", "max_frequency_hz"), 1u);
  EXPECT_EQ(keys::did_you_mean("limts", std::vector<std::string>{"limits", "log"}), "; did you mean 'limits'?");
}

}  // namespace
}  // namespace rheovane::jsonrpc::testing
