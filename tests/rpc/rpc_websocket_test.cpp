// JSON-RPC over WebSocket, and broadcast() of notifications to every session.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <optional>
#include <thread>

#include "rpc_client.hpp"
#include "rpc_test_support.hpp"
#include "ws_client.hpp"

namespace rheovane::rpc_testing {
namespace {

using ::testing::HasSubstr;
using clock = std::chrono::steady_clock;

// Reads messages until one satisfies `match` (others are skipped) or `limit` passes.
template <class Match>
std::optional<json> read_until(cli::WsClient& client, Match match, std::chrono::milliseconds limit = 3s) {
  const auto deadline = clock::now() + limit;
  while (clock::now() < deadline) {
    auto message = client.read(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - clock::now()));
    if (message && match(*message)) return message;
  }
  return std::nullopt;
}

TEST(RpcWebSocket, RequestGetsItsReplyWithTheWebSocketContext) {
  TestServer s;
  cli::WsClient client(s.url(), 5s);
  EXPECT_EQ(client.call("echo", json{{"v", 2}}), json::parse(R"({"v":2})"));
  const auto who = client.call("who");
  EXPECT_EQ(who.at("transport"), "websocket");
  EXPECT_THAT(who.at("peer").get<std::string>(), HasSubstr("127.0.0.1:"));
  EXPECT_THROW(client.call("busy"), cli::RpcCallError);
}

TEST(RpcWebSocket, MalformedMessageGetsAParseError) {
  TestServer s;
  cli::WsClient client(s.url(), 5s);
  client.send_text("{not json");
  const auto reply = client.read(3s);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->at("error").at("code"), jsonrpc::code::parse_error);
}

TEST(RpcWebSocket, NotificationsGetNoReply) {
  TestServer s;
  cli::WsClient client(s.url(), 5s);
  client.send(jsonrpc::make_notification("echo", json::array({1})));
  client.send(jsonrpc::make_notification("no.such.method", json::object()));
  EXPECT_FALSE(client.read(300ms));
  EXPECT_EQ(client.call("echo", json{{"still", "here"}}).at("still"), "here");
}

TEST(RpcWebSocket, BroadcastReachesEverySession) {
  TestServer s;
  cli::WsClient first(s.url(), 5s);
  cli::WsClient second(s.url(), 5s);
  ASSERT_TRUE(eventually([&] { return s.server.sessions() == 2; }));
  s.server.broadcast(jsonrpc::make_notification("sweep.progress", json{{"step", 4}}));
  for (auto* client : {&first, &second}) {
    const auto message = client->read(3s);
    ASSERT_TRUE(message);
    EXPECT_EQ(*message, json::parse(R"({"jsonrpc":"2.0","method":"sweep.progress","params":{"step":4}})"));
  }
  EXPECT_EQ(s.server.dropped_messages(), 0U);
}

TEST(RpcWebSocket, SendToReachesOnlyTheAddressedSession) {
  TestServer s;
  cli::WsClient addressed(s.url(), 5s);
  cli::WsClient bystander(s.url(), 5s);
  const auto peer = addressed.call("who").at("peer").get<std::string>();
  EXPECT_TRUE(s.server.send_to(peer, jsonrpc::make_notification("live.sample", json{{"theta", 1.5}})));
  const auto message = addressed.read(3s);
  ASSERT_TRUE(message);
  EXPECT_EQ(message->at("method"), "live.sample");
  EXPECT_FALSE(bystander.read(200ms)) << "send_to() must not reach other sessions";
  EXPECT_FALSE(s.server.send_to("127.0.0.1:1", jsonrpc::make_notification("live.sample", nullptr)));
}

TEST(RpcWebSocket, SendToAClosedSessionReportsFalse) {
  TestServer s;
  std::string peer;
  {
    cli::WsClient gone(s.url(), 5s);
    peer = gone.call("who").at("peer").get<std::string>();
  }
  EXPECT_TRUE(eventually([&] { return !s.server.send_to(peer, jsonrpc::make_notification("live.sample", nullptr)); }));
}

TEST(RpcWebSocket, NotificationsArrivingDuringACallAreKeptForRead) {
  TestServer s;
  cli::WsClient client(s.url(), 5s);
  ASSERT_TRUE(eventually([&] { return s.server.sessions() == 1; }));
  s.server.broadcast(jsonrpc::make_notification("tick", json{{"n", 1}}));
  EXPECT_EQ(client.call("echo", json{{"r", 1}}).at("r"), 1);
  const auto kept = client.read(1s);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->at("method"), "tick");
}

TEST(RpcWebSocket, ClosedSessionsAreForgotten) {
  TestServer s;
  {
    cli::WsClient client(s.url(), 5s);
    ASSERT_TRUE(eventually([&] { return s.server.sessions() == 1; }));
  }
  EXPECT_TRUE(eventually([&] { return s.server.sessions() == 0; }));
  s.server.broadcast(jsonrpc::make_notification("tick", nullptr));  // nobody to reach: must not fail
}

TEST(RpcWebSocket, StalledClientOverflowsItsQueueWithoutBlockingBroadcast) {
  daemon::ServerOptions options;
  options.queue_limit = 8;
  TestServer s(options);
  StalledWebSocket stalled(s.port());
  cli::WsClient healthy(s.url(), 5s);
  ASSERT_TRUE(eventually([&] { return s.server.sessions() == 2; }));

  // 400 x 64 KiB (25 MiB) is far beyond what the stalled peer's socket buffers hold, so a
  // broadcast that waited for it would never return. Each call costs only the JSON dump; the
  // bound is loose for sanitizer builds on loaded machines.
  const auto payload = jsonrpc::make_notification("spectrum", json{{"bins", std::string(64 * 1024, 'p')}});
  auto slowest = clock::duration::zero();
  for (int i = 0; i < 400; ++i) {
    const auto start = clock::now();
    s.server.broadcast(payload);
    slowest = std::max(slowest, clock::now() - start);
  }
  EXPECT_LT(slowest, 2s) << "broadcast() must never wait for a slow client";
  EXPECT_GT(s.server.dropped_messages(), 0U);

  // The healthy client drains what it was sent and still receives later notifications.
  while (healthy.read(300ms)) {
  }
  s.server.broadcast(jsonrpc::make_notification("sweep.done", json{{"run", 1}}));
  EXPECT_TRUE(read_until(healthy, [](const json& m) { return m.value("method", "") == "sweep.done"; }));
  EXPECT_EQ(healthy.call("echo", json{{"ok", true}}).at("ok"), true);
}

TEST(RpcWebSocket, RepliesAreNeverDroppedWhenAClientPipelinesRequests) {
  daemon::ServerOptions options;
  options.queue_limit = 4;  // far fewer than the requests in flight: reading pauses instead
  TestServer s(options);
  cli::WsClient client(s.url(), 5s);
  // Small requests (they fit in the socket buffers, so sending never blocks), large replies
  // (6 MiB in all, more than the buffers hold): the server's queue fills while we are not
  // reading, it stops reading requests, and resumes as we read the replies.
  constexpr int requests = 100;
  const int served_before = blobs_served().load();
  for (int id = 1; id <= requests; ++id) {
    client.send(jsonrpc::make_request("blob", json{{"bytes", 64 * 1024}, {"n", id}}, id));
  }
  // The event, not a guess of its time: the server has answered more requests than its queue
  // holds while we were not reading, so its queue has been full.
  ASSERT_TRUE(eventually([&] { return blobs_served().load() - served_before > static_cast<int>(options.queue_limit); }, 10s))
      << blobs_served().load() - served_before << " served";
  for (int id = 1; id <= requests; ++id) {
    const auto reply = client.read(3s);
    ASSERT_TRUE(reply) << "reply " << id << " missing";
    EXPECT_EQ(reply->at("id"), id);
    EXPECT_EQ(reply->at("result").at("n"), id);
  }
  EXPECT_EQ(s.server.dropped_messages(), 0U);
}

TEST(RpcWebSocket, BatchOverWebSocket) {
  TestServer s;
  cli::WsClient client(s.url(), 5s);
  client.send(json::array({jsonrpc::make_request("echo", json{{"a", 1}}, 1), jsonrpc::make_notification("echo", nullptr),
                           jsonrpc::make_request("nope", nullptr, 2)}));
  const auto reply = client.read(3s);
  ASSERT_TRUE(reply);
  ASSERT_TRUE(reply->is_array());
  ASSERT_EQ(reply->size(), 2U);
  EXPECT_EQ(reply->at(1).at("error").at("code"), jsonrpc::code::method_not_found);
}

TEST(RpcWebSocket, OversizeMessageClosesThatSessionOnly) {
  daemon::ServerOptions options;
  options.body_limit = 16 * 1024;
  TestServer s(options);
  cli::WsClient greedy(s.url(), 5s);
  cli::WsClient polite(s.url(), 5s);
  // The server closes (1009) as soon as it sees the frame's size, so the send itself may fail.
  EXPECT_THROW(
      {
        greedy.send_text(jsonrpc::make_request("echo", json{{"pad", std::string(64 * 1024, 'x')}}, 1).dump());
        while (greedy.read(3s)) {
        }
        throw std::runtime_error("no close within 3 s");
      },
      cli::ConnectionError);
  EXPECT_EQ(polite.call("echo", json{{"fine", 1}}).at("fine"), 1);
}

TEST(RpcWebSocket, PlainHttpClientsCanUseTheSameServerAlongside) {
  TestServer s;
  cli::WsClient ws(s.url(), 5s);
  cli::RpcClient http(s.url(), 5s);
  EXPECT_EQ(http.call("echo", json{{"via", "http"}}).at("via"), "http");
  EXPECT_EQ(ws.call("echo", json{{"via", "ws"}}).at("via"), "ws");
}

}  // namespace
}  // namespace rheovane::rpc_testing
