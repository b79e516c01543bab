// Single requests and notifications through Dispatcher::handle, as raw text: every error code.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "jsonrpc_test_support.hpp"

namespace rheovane::jsonrpc::testing {
namespace {

using ::testing::HasSubstr;

TEST(JsonRpcDispatcher, AnswersARequestWithItsResultAndId) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"echo","params":{"a":1},"id":7})");
  EXPECT_EQ(r, json::parse(R"({"jsonrpc":"2.0","result":{"a":1},"id":7})"));
}

TEST(JsonRpcDispatcher, EchoesStringAndNullIds) {
  const auto d = make_test_dispatcher();
  EXPECT_EQ(reply_to(d, R"({"jsonrpc":"2.0","method":"echo","params":[],"id":"abc"})").at("id"), "abc");
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"echo","params":[1,2],"id":null})");
  EXPECT_TRUE(r.at("id").is_null());
  EXPECT_EQ(r.at("result"), json::array({1, 2}));
}

TEST(JsonRpcDispatcher, MissingParamsReachTheHandlerAsAnEmptyObject) {
  const auto d = make_test_dispatcher();
  EXPECT_EQ(reply_to(d, R"({"jsonrpc":"2.0","method":"echo","id":1})").at("result"), json::object());
}

TEST(JsonRpcDispatcher, PassesTheCallContextToTheHandler) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"who","id":1})", CallContext{"http", "127.0.0.1:5555"});
  EXPECT_EQ(r.at("result"), json::parse(R"({"transport":"http","peer":"127.0.0.1:5555"})"));
}

TEST(JsonRpcDispatcher, ParseErrorHasCode32700AndNullId) {
  const auto d = make_test_dispatcher();
  for (const auto* bad : {R"({"jsonrpc":"2.0","method":"echo","id":1)", "", "nonsense", R"({"jsonrpc":"2.0",})"}) {
    SCOPED_TRACE(bad);
    const auto r = reply_to(d, bad);
    expect_error(r, code::parse_error, nullptr);
    EXPECT_THAT(r.at("error").at("message").get<std::string>(), HasSubstr("not valid JSON"));
  }
}

TEST(JsonRpcDispatcher, InvalidRequestsHaveCode32600) {
  const auto d = make_test_dispatcher();
  struct Case {
    const char* request;
    json id;
    const char* names;
  };
  const Case cases[] = {
      {R"({"method":"echo","id":1})", 1, "jsonrpc"},
      {R"({"jsonrpc":"1.0","method":"echo","id":1})", 1, "jsonrpc"},
      {R"({"jsonrpc":2.0,"method":"echo","id":1})", 1, "jsonrpc"},
      {R"({"jsonrpc":"2.0","id":1})", 1, "method"},
      {R"({"jsonrpc":"2.0","method":1,"params":"bar"})", nullptr, "method"},
      {R"({"jsonrpc":"2.0","method":"echo","params":"bar","id":2})", 2, "params"},
      {R"({"jsonrpc":"2.0","method":"echo","params":3,"id":2})", 2, "params"},
      {R"({"jsonrpc":"2.0","method":"echo","id":{"x":1}})", nullptr, "id"},
      {R"({"jsonrpc":"2.0","method":"echo","id":[1]})", nullptr, "id"},
      {R"({"jsonrpc":"2.0","method":"echo","id":true})", nullptr, "id"},
      {R"("just a string")", nullptr, "request object"},
      {R"(42)", nullptr, "request object"},
      {R"({"foo":"boo"})", nullptr, "jsonrpc"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.request);
    const auto r = reply_to(d, c.request);
    expect_error(r, code::invalid_request, c.id);
    EXPECT_THAT(r.at("error").at("message").get<std::string>(), HasSubstr(c.names));
  }
}

TEST(JsonRpcDispatcher, UnknownMethodHasCode32601AndNamesTheMethod) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"sweep.strat","id":3})");
  expect_error(r, code::method_not_found, 3);
  EXPECT_THAT(r.at("error").at("message").get<std::string>(), HasSubstr("'sweep.strat'"));
}

TEST(JsonRpcDispatcher, ReservedNamesOtherThanDiscoverAreNotFound) {
  const auto d = make_test_dispatcher();
  expect_error(reply_to(d, R"({"jsonrpc":"2.0","method":"rpc.secret","id":3})"), code::method_not_found, 3);
}

TEST(JsonRpcDispatcher, InvalidParamsHaveCode32602AndTheHelpersMessage) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"shake","params":{"amplitude_mm":5},"id":4})");
  expect_error(r, code::invalid_params, 4);
  EXPECT_EQ(r.at("error").at("message"), "invalid parameter 'amplitude_mm': 5 is outside the allowed range [0.001, 0.2] mm");
  EXPECT_EQ(r.at("error").at("data").at("parameter"), "amplitude_mm");
}

TEST(JsonRpcDispatcher, ApplicationErrorsKeepTheirCodeMessageAndData) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"busy","id":5})");
  expect_error(r, code::busy, 5);
  EXPECT_EQ(r.at("error").at("message"), "a sweep is already running (run 17)");
  EXPECT_EQ(r.at("error").at("data"), json::parse(R"({"run":17})"));
}

TEST(JsonRpcDispatcher, ErrorsWithoutDataOmitTheDataMember) {
  const auto d = make_test_dispatcher();
  EXPECT_FALSE(reply_to(d, R"({"jsonrpc":"2.0","method":"nope","id":5})").at("error").contains("data"));
}

TEST(JsonRpcDispatcher, HandlerExceptionsBecomeInternalErrorWithTheirMessage) {
  const auto d = make_test_dispatcher();
  auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"explode","id":6})");
  expect_error(r, code::internal_error, 6);
  EXPECT_THAT(r.at("error").at("message").get<std::string>(), HasSubstr("laser frame checksum mismatch"));
  r = reply_to(d, R"({"jsonrpc":"2.0","method":"explode_oddly","id":7})");
  expect_error(r, code::internal_error, 7);
}

TEST(JsonRpcDispatcher, NotificationsGetNoReplyEvenOnError) {
  const auto d = make_test_dispatcher();
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"echo","params":[1]})"));
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"no.such.method"})"));
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"shake","params":{"amplitude_mm":"big"}})"));
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"busy"})"));
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"explode"})"));
}

TEST(JsonRpcDispatcher, NotificationsStillRunTheirHandler) {
  Dispatcher d("t", "1");
  int calls = 0;
  d.add("count", [&](const json&, const CallContext&) { return ++calls; });
  EXPECT_FALSE(d.handle(R"({"jsonrpc":"2.0","method":"count"})"));
  EXPECT_EQ(calls, 1);
}

TEST(JsonRpcDispatcher, ResponsesWithBadUtf8AreStillValidJson) {
  Dispatcher d("t", "1");
  d.add("raw", [](const json&, const CallContext&) { return std::string("ok\xff\xfe"); });
  const auto text = d.handle(R"({"jsonrpc":"2.0","method":"raw","id":1})");
  ASSERT_TRUE(text);
  EXPECT_FALSE(json::parse(*text).is_discarded());
}

TEST(JsonRpcDispatcher, AddRejectsReservedEmptyDuplicateAndNullHandlers) {
  Dispatcher d("t", "1");
  const auto ok = [](const json&, const CallContext&) { return json(); };
  EXPECT_THROW(d.add("rpc.mine", ok), std::invalid_argument);
  EXPECT_THROW(d.add("rpc.discover", ok), std::invalid_argument);
  EXPECT_THROW(d.add("", ok), std::invalid_argument);
  EXPECT_THROW(d.add("x", Handler{}), std::invalid_argument);
  d.add("x", ok);
  EXPECT_THROW(d.add("x", ok), std::invalid_argument);
  EXPECT_THROW(d.add("y", ok, MethodDoc{"s", json::object(), json::object()}), std::invalid_argument);
}

TEST(JsonRpcDispatcher, HandleJsonTakesParsedRequests) {
  const auto d = make_test_dispatcher();
  const auto r = d.handle_json(make_request("echo", json{{"k", "v"}}, 9));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->at("result"), json::parse(R"({"k":"v"})"));
  EXPECT_FALSE(d.handle_json(make_notification("echo", json::array())));
}

TEST(JsonRpcMessages, BuildersMakeSpecShapedMessages) {
  EXPECT_EQ(make_notification("sweep.progress", json{{"step", 3}}),
            json::parse(R"({"jsonrpc":"2.0","method":"sweep.progress","params":{"step":3}})"));
  EXPECT_EQ(make_notification("tick", nullptr), json::parse(R"({"jsonrpc":"2.0","method":"tick"})"));
  EXPECT_EQ(make_request("status", json::object(), 1),
            json::parse(R"({"jsonrpc":"2.0","method":"status","params":{},"id":1})"));
  EXPECT_EQ(make_error_response(code::busy, "busy"), json::parse(R"({"jsonrpc":"2.0","error":{"code":-32000,"message":"busy"},"id":null})"));
}

}  // namespace
}  // namespace rheovane::jsonrpc::testing
