// The whole way in from the network: HTTP request bytes -> Beast's request parser (the server's
// limits) -> http_routes::route -> jsonrpc::Dispatcher -> the daemon's real handlers
// (register_api, register_live_api) on the surrogate scene at pace 0. Bytes that are not an
// HTTP request are also fed as a WebSocket message would be (straight to the dispatcher), so the
// JSON side is fuzzed whatever the framing. Invariants: nothing throws or crashes, every reply
// the dispatcher writes is well-formed JSON-RPC 2.0, and a sweep an input started is aborted and
// joined before the next input (so each input starts from an idle rig).
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>

#include "fuzz_check.hpp"
#include "http_routes.hpp"
#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/live_api.hpp"
#include "rheovane/daemon/live_hub.hpp"
#include "rheovane/sim/rig_factory.hpp"

namespace rheovane::fuzz {
namespace {

namespace http = boost::beast::http;
using jsonrpc::json;

// No SCHED_FIFO and no mlockall: the fuzzer runs for an hour under nice on shared cores, and
// real-time readers would ignore the nice.
daemon::acq::LoopOptions plain_threads() {
  daemon::acq::LoopOptions o;
  o.rt.sched_fifo = false;
  o.rt.lock_memory = false;
  return o;
}

// One daemon for the whole run: building a rig per input would make the fuzzer measure that.
struct Daemon {
  std::filesystem::path dir = std::filesystem::temp_directory_path() / ("rheovane-fuzz-entry-" + std::to_string(::getpid()));
  daemon::DaemonConfig config;
  std::unique_ptr<hal::Rig> rig =
      sim::make_virtual_rig(sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-steel.toml"));
  daemon::RunStore store{dir};
  daemon::LiveHub live{[](const std::string&, const json&) { return true; }};
  daemon::SweepEngine engine{*rig, store, "fuzz", [](const std::string&, const json&) {}, plain_threads()};
  daemon::Supervisor supervisor{*rig, engine, {}, {}};
  jsonrpc::Dispatcher dispatcher{"rheovane", "fuzz"};
  Daemon() {
    // Small, short plans only, so the rig is free again within seconds of a sweep.start.
    config.sweep.dwell_s = 0.05;
    config.sweep.settle_s = 0.0;
    config.limits.max_points = 20;
    config.limits.max_run_hours = 0.005;
    supervisor.start();
    daemon::register_api(dispatcher, {engine, store, config, supervisor});
    daemon::register_live_api(dispatcher, live, engine);
  }
  ~Daemon() {
    engine.abort();
    engine.join();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

Daemon& the_daemon() {
  static Daemon d;
  return d;
}

void check_response_object(const json& r) {
  FUZZ_CHECK(r.is_object());
  FUZZ_CHECK(r.value("jsonrpc", "") == "2.0");
  FUZZ_CHECK(r.contains("id"));
  FUZZ_CHECK(r.contains("result") != r.contains("error"));
  if (r.contains("error")) {
    FUZZ_CHECK(r["error"].is_object() && r["error"].contains("code") && r["error"]["code"].is_number_integer());
    FUZZ_CHECK(r["error"].contains("message") && r["error"]["message"].is_string());
  }
}

void check_rpc_reply(const std::string& text) {
  const json reply = json::parse(text, nullptr, false);
  FUZZ_CHECK(!reply.is_discarded());
  if (reply.is_array()) {
    FUZZ_CHECK(!reply.empty());
    for (const auto& r : reply) check_response_object(r);
  } else {
    check_response_object(reply);
  }
}

// Parses `bytes` the way the server does (same body limit); false when they are no request.
bool parse_http(std::string_view bytes, daemon::http_routes::Request& out) {
  http::request_parser<http::string_body> parser;
  parser.body_limit(daemon::ServerOptions{}.body_limit);
  parser.eager(true);
  boost::beast::error_code ec;
  parser.put(boost::asio::buffer(bytes.data(), bytes.size()), ec);
  if (ec || !parser.is_done()) return false;
  const auto& m = parser.get();
  out.method = std::string(m.method_string());
  out.target = std::string(m.target());
  out.content_type = std::string(m[http::field::content_type]);
  out.body = m.body();
  return true;
}

// No subscription carried to the next input, and no pile of run files (run.list would get slower
// with every sweep an input started): they are cleared whenever the rig is idle.
void tidy(Daemon& d) {
  d.live.unsubscribe("127.0.0.1:40001");
  if (d.engine.running()) return;
  std::error_code ec;
  std::size_t files = 0;
  for (auto it = std::filesystem::directory_iterator(d.dir, ec); !ec && it != std::filesystem::directory_iterator(); ++it) ++files;
  if (files < 20) return;
  for (const auto& e : std::filesystem::directory_iterator(d.dir, ec)) std::filesystem::remove_all(e.path(), ec);
}

}  // namespace

int rpc_entry(const std::uint8_t* data, std::size_t size) {
  Daemon& d = the_daemon();
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  daemon::http_routes::Request request;
  if (parse_http(bytes, request)) {
    const auto reply = daemon::http_routes::route(request, d.dispatcher, {"http", "127.0.0.1:40000"});
    FUZZ_CHECK(reply.status >= 200 && reply.status < 600);
    if (reply.content_type == "application/json") check_rpc_reply(reply.body);
  } else {
    const auto reply = d.dispatcher.handle(bytes, {"websocket", "127.0.0.1:40001"});
    if (reply) check_rpc_reply(*reply);
  }
  tidy(d);
  return 0;
}

}  // namespace rheovane::fuzz
