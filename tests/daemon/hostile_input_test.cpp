// Issue 11's hostile inputs that reach the daemon's own code, each as a regression test: through
// the Dispatcher with the real handlers (register_api, register_live_api) on the surrogate rig,
// and through the config loader. Nothing may start a sweep; every refusal names what was wrong.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/config_keys.hpp"
#include "rheovane/daemon/live_api.hpp"
#include "rheovane/daemon/live_hub.hpp"
#include "rheovane/sim/rig_factory.hpp"

using namespace rheovane;
using namespace rheovane::daemon;
using jsonrpc::json;
using ::testing::HasSubstr;

namespace {

struct Daemon {
  std::filesystem::path dir = std::filesystem::temp_directory_path() / ("rheovane-hostile-" + std::to_string(::getpid()));
  DaemonConfig config;
  std::unique_ptr<hal::Rig> rig = sim::make_virtual_rig(sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-steel.toml"));
  RunStore store{dir};
  LiveHub live{[](const std::string&, const json&) { return true; }};
  SweepEngine engine{*rig, store, "scene", [](const std::string&, const json&) {}};
  Supervisor supervisor{*rig, engine, {}, {}};
  jsonrpc::Dispatcher d{"rheovane", "test"};
  Daemon() {
    supervisor.start();
    register_api(d, {engine, store, config, supervisor});
    register_live_api(d, live, engine);
  }
  ~Daemon() {
    engine.abort();
    engine.join();
    std::filesystem::remove_all(dir);
  }
  json call_text(const std::string& text) { return json::parse(d.handle(text).value()); }
  json call(const std::string& method, const json& params) {
    return call_text(json{{"jsonrpc", "2.0"}, {"id", 1}, {"method", method}, {"params", params}}.dump());
  }
};

json good_sweep() { return {{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 100}, {"step_hz", 35}}; }

std::string error_message(const json& r) {
  EXPECT_TRUE(r.contains("error")) << r.dump();
  return r.value("error", json::object()).value("message", "");
}

}  // namespace

TEST(HostileRpc, TypoDwelSIsRefusedNamingDwellS) {
  Daemon x;
  json p = good_sweep();
  p["dwel_s"] = 0.1;
  const json r = x.call("sweep.start", p);
  EXPECT_EQ(r["error"]["code"], -32602);
  EXPECT_THAT(error_message(r), HasSubstr("unknown parameter 'dwel_s' for 'sweep.start'; did you mean 'dwell_s'?"));
  EXPECT_FALSE(x.engine.running());
}

TEST(HostileRpc, DeepNestingAndHugeNumbersInSweepParametersNeverReachTheRig) {
  Daemon x;
  const json deep = x.call_text(R"({"jsonrpc":"2.0","id":1,"method":"sweep.start","params":{"amplitude_mm":)" +
                                std::string(100000, '[') + std::string(100000, ']') + "}}");
  EXPECT_EQ(deep["error"]["code"], -32600);
  EXPECT_THAT(error_message(deep), HasSubstr("rpc_max_depth"));
  const json params_deep = x.call_text(R"({"jsonrpc":"2.0","id":1,"method":"run.get","params":)" + std::string(400000, '['));
  EXPECT_EQ(params_deep["error"]["code"], -32600);
  const json huge = x.call_text(R"({"jsonrpc":"2.0","id":1,"method":"sweep.start","params":{"amplitude_mm":0.026,"start_hz":1e400,"stop_hz":100}})");
  EXPECT_EQ(huge["error"]["code"], -32700);
  EXPECT_THAT(error_message(huge), HasSubstr("1e400"));
  EXPECT_FALSE(x.engine.running());
  EXPECT_TRUE(x.call("sweep.status", json::object()).contains("result")) << "the daemon keeps serving";
}

TEST(HostileRpc, TheReportedPlanOf497600PointsWithAnHourOfDwellIsRefused) {
  Daemon x;
  const json r = x.call("sweep.start", {{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 527.5}, {"step_hz", 0.001},
                                        {"dwell_s", 3600}});
  EXPECT_EQ(r["error"]["code"], -32602);
  EXPECT_THAT(error_message(r), HasSubstr("max_points"));
  json list = good_sweep();
  list.erase("start_hz");
  list.erase("stop_hz");
  list.erase("step_hz");
  list["frequencies_hz"] = json::array();
  for (int i = 0; i < 497600; ++i) list["frequencies_hz"].push_back(30.0 + i * 1e-3);
  const json listed = x.call("sweep.start", list);
  EXPECT_EQ(listed["error"]["code"], -32602);
  EXPECT_THAT(error_message(listed), HasSubstr("497600 frequencies, above [limits] max_points = 2000"));
  EXPECT_FALSE(x.engine.running());
}

TEST(HostileRpc, PlanSizeCountsRepeatsAndDurationIsCappedByMaxRunHours) {
  Daemon x;
  json p = {{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 100}, {"step_hz", 1}, {"repeats", 30}};  // 71 x 30
  const json size = x.call("sweep.start", p);
  EXPECT_THAT(error_message(size), HasSubstr("2130 points (71 frequencies x 30 repeats), above [limits] max_points"));
  p = good_sweep();  // 3 points
  p["dwell_s"] = 3600;
  p["repeats"] = 9;  // 27 points x (1 s settle + 3600 s) > 24 h
  const json hours = x.call("sweep.start", p);
  EXPECT_THAT(error_message(hours), HasSubstr("max_run_hours = 24 h"));
  EXPECT_FALSE(x.engine.running());
}

TEST(HostileRpc, RepeatsAndSegmentLengthMustBeWholeNumbersInRange) {
  Daemon x;
  for (const auto& [name, value] : std::vector<std::pair<std::string, json>>{
           {"repeats", 1.5}, {"repeats", 0}, {"repeats", 1e9}, {"psd_nperseg", 1e9}, {"psd_nperseg", 100.5}, {"psd_nperseg", 8}}) {
    json p = good_sweep();
    p[name] = value;
    const json r = x.call("sweep.start", p);
    EXPECT_EQ(r["error"]["code"], -32602) << name << "=" << value;
    EXPECT_THAT(error_message(r), HasSubstr(name));
  }
  EXPECT_FALSE(x.engine.running());
}

TEST(HostileRpc, EveryDocumentedParameterOfEveryMethodIsAccepted) {
  // The strict check reads MethodDoc::params: a handler reading a parameter its doc forgot would
  // refuse its own callers. Each documented name must get past the check (any other error is fine).
  Daemon x;
  const json doc = x.call("rpc.discover", json::object())["result"];
  ASSERT_GE(doc["methods"].size(), 9u);
  for (const auto& m : doc["methods"]) {
    for (const auto& p : m["params"]) {
      const json r = x.call(m["name"], {{p["name"].get<std::string>(), nullptr}});
      EXPECT_THAT(r.dump(), ::testing::Not(HasSubstr("unknown parameter"))) << m["name"] << " " << p["name"];
    }
    const json typo = x.call(m["name"], {{"no_such_parameter", 1}});
    EXPECT_THAT(error_message(typo), HasSubstr("unknown parameter 'no_such_parameter'")) << m["name"];
  }
  x.engine.abort();
}

TEST(HostileConfig, AMisspelledLimitIsRefusedWithFileLineAndTheKeyMeant) {
  try {
    parse_config("[limits]\nmin_frequency_hz = 5.0\nmax_frequncy_hz = 800\n", "lab.toml");
    FAIL() << "a typo was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("lab.toml:3: unknown key 'limits.max_frequncy_hz' (did you mean 'limits.max_frequency_hz'?)"));
  }
}

TEST(HostileConfig, AMisspelledTableIsRefusedWithTheTableMeant) {
  try {
    parse_config("[server]\nport = 7410\n\n[limts]\nmax_frequency_hz = 800\n", "lab.toml");
    FAIL() << "a misspelled table was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("lab.toml:4: unknown table [limts] (did you mean [limits]?)"));
  }
}

TEST(HostileConfig, AKeyInTheWrongTableOrAtTheTopIsRefusedWithItsTable) {
  try {
    parse_config("port = 7410\n[limits]\ndwell_s = 2\n", "lab.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("lab.toml:1: unknown key 'port' (did you mean 'server.port'?)"));
    EXPECT_THAT(e.what(), HasSubstr("lab.toml:3: unknown key 'limits.dwell_s' (did you mean 'sweep.dwell_s'?)"));
  }
}
