#pragma once
// A dispatcher with a few methods, and helpers to drive it with raw request text the way a
// transport would (json-rpc-cxx's in-memory connector idea).
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::jsonrpc::testing {

inline Dispatcher make_test_dispatcher() {
  Dispatcher d("rheovaned", "9.8.7");
  d.add("echo", [](const json& params, const CallContext&) { return params; },
        MethodDoc{"Returns its params", json::array({{{"name", "anything"}, {"schema", json::object()}}}),
                  json{{"name", "params"}, {"schema", json::object()}}, /*open_params=*/true});
  d.add("shake", [](const json& params, const CallContext&) {
    return json{{"amplitude_mm", require_number(params, "amplitude_mm", 0.001, 0.2)}};
  }, MethodDoc{"Checks an amplitude", json::array({{{"name", "amplitude_mm"}, {"schema", {{"type", "number"}}}}})});
  d.add("who", [](const json&, const CallContext& ctx) { return json{{"transport", ctx.transport}, {"peer", ctx.peer}}; });
  d.add("busy", [](const json&, const CallContext&) -> json {
    throw RpcError(code::busy, "a sweep is already running (run 17)", json{{"run", 17}});
  });
  d.add("explode", [](const json&, const CallContext&) -> json { throw std::runtime_error("laser frame checksum mismatch"); });
  d.add("explode_oddly", [](const json&, const CallContext&) -> json { throw 42; });
  return d;
}

// Parses the response text (fails the test when there is none).
inline json reply_to(const Dispatcher& d, const std::string& request, const CallContext& ctx = {}) {
  const auto text = d.handle(request, ctx);
  if (!text) {
    ADD_FAILURE() << "no reply to " << request;
    return nullptr;
  }
  return json::parse(*text);
}

inline void expect_error(const json& response, int code, const json& id) {
  ASSERT_TRUE(response.is_object()) << response;
  EXPECT_EQ(response.at("jsonrpc"), "2.0") << response;
  ASSERT_TRUE(response.contains("error")) << response;
  EXPECT_FALSE(response.contains("result")) << response;
  EXPECT_EQ(response.at("error").at("code"), code) << response;
  EXPECT_TRUE(response.at("error").at("message").is_string()) << response;
  EXPECT_EQ(response.at("id"), id) << response;
}

}  // namespace rheovane::jsonrpc::testing
