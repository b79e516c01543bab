// The HTTP routing decisions, without a server.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "http_routes.hpp"
#include "rpc_test_support.hpp"

namespace rheovane::rpc_testing {
namespace {

using daemon::http_routes::Reply;
using daemon::http_routes::Request;
using daemon::http_routes::route;
using ::testing::HasSubstr;

Reply route_of(const Request& request) {
  static const auto dispatcher = make_dispatcher();
  return route(request, dispatcher, jsonrpc::CallContext{"http", "127.0.0.1:1", "", ""});
}

TEST(HttpRoutes, PostRpcWithJsonGoesToTheDispatcher) {
  const auto reply = route_of({"POST", "/rpc", "application/json", R"({"jsonrpc":"2.0","method":"who","id":1})"});
  EXPECT_EQ(reply.status, 200U);
  EXPECT_EQ(reply.content_type, "application/json");
  EXPECT_EQ(json::parse(reply.body).at("result").at("transport"), "http");
}

TEST(HttpRoutes, ContentTypeParametersAndCaseAreAccepted) {
  EXPECT_EQ(route_of({"POST", "/rpc", "Application/JSON; charset=utf-8", R"({"jsonrpc":"2.0","method":"echo","id":1})"}).status,
            200U);
}

TEST(HttpRoutes, NotificationIs204WithNoBody) {
  const auto reply = route_of({"POST", "/rpc", "application/json", R"({"jsonrpc":"2.0","method":"echo"})"});
  EXPECT_EQ(reply.status, 204U);
  EXPECT_TRUE(reply.body.empty());
}

TEST(HttpRoutes, OtherContentTypesAre415WithAHint) {
  const auto reply = route_of({"POST", "/rpc", "application/x-www-form-urlencoded", "{}"});
  EXPECT_EQ(reply.status, 415U);
  EXPECT_THAT(reply.body, HasSubstr("Content-Type: application/json"));
}

TEST(HttpRoutes, GetRpcIs405AllowingPost) {
  const auto reply = route_of({"GET", "/rpc", "", ""});
  EXPECT_EQ(reply.status, 405U);
  EXPECT_EQ(reply.allow, "POST");
  EXPECT_THAT(reply.body, HasSubstr("POST"));
}

TEST(HttpRoutes, UnknownPathIs404SayingWhereTheApiIs) {
  const auto reply = route_of({"GET", "/api/v1/status", "", ""});
  EXPECT_EQ(reply.status, 404U);
  EXPECT_THAT(reply.body, HasSubstr("'/api/v1/status'"));
  EXPECT_THAT(reply.body, HasSubstr("POST /rpc"));
}

TEST(HttpRoutes, IndexPageNamesTheServiceAndTheApi) {
  const auto reply = route_of({"GET", "/?from=browser", "", ""});
  EXPECT_EQ(reply.status, 200U);
  EXPECT_THAT(reply.body, HasSubstr("rheovaned-test 0.0.1"));
  EXPECT_THAT(reply.body, HasSubstr("/ws"));
}

TEST(HttpRoutes, PlainGetOnTheWebSocketPathIs426) {
  EXPECT_EQ(route_of({"GET", "/ws", "", ""}).status, 426U);
}

TEST(HttpRoutes, RejectionTextsSayHowToFixTheRequest) {
  EXPECT_EQ(daemon::http_routes::payload_too_large(1024).status, 413U);
  EXPECT_THAT(daemon::http_routes::payload_too_large(1024).body, HasSubstr("1024 bytes"));
  EXPECT_EQ(daemon::http_routes::bad_http_request("bad method").status, 400U);
}

}  // namespace
}  // namespace rheovane::rpc_testing
