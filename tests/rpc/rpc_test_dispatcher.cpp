// The small dispatcher the transport tests serve (no Beast here, so pure tests can use it).
#include <atomic>

#include "rpc_test_support.hpp"

namespace rheovane::rpc_testing {

jsonrpc::Dispatcher make_dispatcher() {
  jsonrpc::Dispatcher d("rheovaned-test", "0.0.1");
  d.add("echo", [](const json& params, const jsonrpc::CallContext&) { return params; }, {"Returns its params", json::array(), json::object(), /*open_params=*/true});
  d.add("who", [](const json&, const jsonrpc::CallContext& ctx) {
    return json{{"transport", ctx.transport}, {"peer", ctx.peer}};
  });
  d.add("busy", [](const json&, const jsonrpc::CallContext&) -> json {
    throw jsonrpc::RpcError(jsonrpc::code::busy, "a sweep is already running", json{{"run", 3}});
  });
  d.add("blob", [](const json& params, const jsonrpc::CallContext&) {
    const auto bytes = jsonrpc::require_integer(params, "bytes", 0, 1 << 24);
    ++blobs_served();
    return json{{"n", params.value("n", 0)}, {"blob", std::string(static_cast<std::size_t>(bytes), 'b')}};
  }, {"A string of `bytes` bytes", json::array({{{"name", "bytes"}}, {{"name", "n"}}})});
  d.add("add", [](const json& params, const jsonrpc::CallContext&) {
    return jsonrpc::require_number(params, "a", -1e6, 1e6) + jsonrpc::require_number(params, "b", -1e6, 1e6);
  }, {"a + b", json::array({{{"name", "a"}}, {{"name", "b"}}})});
  return d;
}

std::atomic<int>& blobs_served() {
  static std::atomic<int> n{0};
  return n;
}

}  // namespace rheovane::rpc_testing
