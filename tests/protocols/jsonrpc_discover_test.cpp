// rpc.discover: an OpenRPC 1.2.6 document built from the MethodDoc of every added method.
#include <gtest/gtest.h>

#include <set>

#include "jsonrpc_test_support.hpp"

namespace rheovane::jsonrpc::testing {
namespace {

TEST(JsonRpcDiscover, ReturnsAnOpenRpcDocumentWithEveryAddedMethod) {
  const auto d = make_test_dispatcher();
  const auto r = reply_to(d, R"({"jsonrpc":"2.0","method":"rpc.discover","id":1})");
  const auto& doc = r.at("result");
  EXPECT_EQ(doc.at("openrpc"), "1.2.6");
  EXPECT_EQ(doc.at("info").at("title"), "rheovaned");
  EXPECT_EQ(doc.at("info").at("version"), "9.8.7");
  std::set<std::string> names;
  for (const auto& m : doc.at("methods")) {
    names.insert(m.at("name").get<std::string>());
    EXPECT_TRUE(m.at("summary").is_string());
    EXPECT_TRUE(m.at("params").is_array());
    EXPECT_TRUE(m.at("result").is_object());
    EXPECT_TRUE(m.at("result").contains("name")) << "OpenRPC 1.2.6 result descriptors need a name: " << m;
  }
  EXPECT_EQ(names, (std::set<std::string>{"busy", "echo", "explode", "explode_oddly", "shake", "who"}));
  EXPECT_EQ(doc, d.openrpc_document());
}

TEST(JsonRpcDiscover, CarriesTheMethodDocAsGiven) {
  const auto d = make_test_dispatcher();
  const auto doc = d.openrpc_document();
  for (const auto& m : doc.at("methods")) {
    if (m.at("name") != "echo") continue;
    EXPECT_EQ(m.at("summary"), "Returns its params");
    EXPECT_EQ(m.at("params"), json::parse(R"([{"name":"anything","schema":{}}])"));
    EXPECT_EQ(m.at("result"), json::parse(R"({"name":"params","schema":{}})"));
    return;
  }
  FAIL() << "echo missing from the OpenRPC document";
}

TEST(JsonRpcDiscover, SeesMethodsAddedAfterConstructionAndSurvivesMoves) {
  Dispatcher original("svc", "1");
  original.add("late", [](const json&, const CallContext&) { return 1; }, MethodDoc{"added late"});
  const Dispatcher moved = std::move(original);
  const auto r = reply_to(moved, R"({"jsonrpc":"2.0","method":"rpc.discover","id":1})");
  ASSERT_EQ(r.at("result").at("methods").size(), 1U);
  EXPECT_EQ(r.at("result").at("methods")[0].at("name"), "late");
}

}  // namespace
}  // namespace rheovane::jsonrpc::testing
