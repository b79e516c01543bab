#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "rheovane/daemon/api.hpp"
#include "rheovane/sim/rig_factory.hpp"

using namespace rheovane;
using namespace rheovane::daemon;
using jsonrpc::json;

namespace {

// The API exercised through the dispatcher with raw strings: no sockets.
struct ApiFixture {
  std::filesystem::path dir = std::filesystem::temp_directory_path() / ("rheovane-api-" + std::to_string(::getpid()));
  DaemonConfig config;
  std::unique_ptr<hal::Rig> rig = sim::make_virtual_rig(sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-steel.toml"));
  RunStore store{dir};
  SweepEngine engine{*rig, store, "scene", [](const std::string&, const json&) {}};
  Supervisor supervisor{*rig, engine, {}, {}};
  jsonrpc::Dispatcher d{"rheovane", "test"};
  ApiFixture() {
    supervisor.start();
    register_api(d, {engine, store, config, supervisor});
  }
  ~ApiFixture() {
    engine.abort();
    engine.join();
    std::filesystem::remove_all(dir);
  }
  json call(const std::string& method, const json& params) {
    const auto reply = d.handle(json{{"jsonrpc", "2.0"}, {"id", 1}, {"method", method}, {"params", params}}.dump());
    return json::parse(*reply);
  }
};

}  // namespace

TEST(Api, BadSweepParametersGetInvalidParamsNamingTheParameter) {
  ApiFixture fx;
  struct Case {
    json params;
    std::string mentions;
  };
  const std::vector<Case> cases = {
      {{{"amplitude_mm", 5.0}, {"start_hz", 30}, {"stop_hz", 100}}, "amplitude_mm"},
      {{{"amplitude_mm", 0.026}, {"start_hz", 0}, {"stop_hz", 100}}, "start_hz"},
      {{{"amplitude_mm", 0.026}, {"frequencies_hz", {-10}}}, "frequencies_hz"},
      {{{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 100}, {"dwell_s", 0}}, "dwell_s"},
      {{{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 100}, {"material", "sand"}}, "material"},
      {{{"start_hz", 30}, {"stop_hz", 100}}, "amplitude_mm"},
      {json::array({1, 2}), "named parameters"},
  };
  for (const auto& c : cases) {
    const json r = fx.call("sweep.start", c.params);
    ASSERT_TRUE(r.contains("error")) << r.dump();
    EXPECT_EQ(r["error"]["code"], -32602) << r.dump();
    EXPECT_NE(r["error"]["message"].get<std::string>().find(c.mentions), std::string::npos) << r.dump();
  }
  EXPECT_FALSE(fx.engine.running()) << "a rejected request must not touch the rig";
}

TEST(Api, AbortWithoutSweepIsAnApplicationError) {
  ApiFixture fx;
  const json r = fx.call("sweep.abort", json::object());
  EXPECT_EQ(r["error"]["code"], jsonrpc::code::not_running);
}

TEST(Api, UnknownRunIsNotFound) {
  ApiFixture fx;
  const json r = fx.call("run.get", {{"id", "run-nope"}});
  EXPECT_EQ(r["error"]["code"], jsonrpc::code::not_found);
}

TEST(Api, SecondStartWhileASweepHoldsTheRigIsBusy) {
  // A plan of 68 points of 5 s cannot end before the next call (microseconds later), and the
  // pause holds it there: the second sweep.start meets a sweep that is certainly still running.
  ApiFixture fx;
  const json ok = fx.call("sweep.start", {{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 700},
                                          {"step_hz", 10}, {"dwell_s", 5}});
  ASSERT_TRUE(ok.contains("result")) << ok.dump();
  // Armed within moments (the rig's outputs set); pause needs the sweep running.
  json paused;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    paused = fx.call("sweep.pause", {{"now", true}});
  } while (!paused.contains("result") && std::chrono::steady_clock::now() < until &&
           (std::this_thread::sleep_for(std::chrono::milliseconds(5)), true));
  ASSERT_TRUE(paused.contains("result")) << "the long sweep must still be running: " << paused.dump();
  const json busy = fx.call("sweep.start", {{"amplitude_mm", 0.026}, {"frequencies_hz", {120}}});
  ASSERT_TRUE(busy.contains("error")) << busy.dump();
  EXPECT_EQ(busy["error"]["code"], jsonrpc::code::busy) << busy.dump();
  EXPECT_NE(busy["error"]["message"].get<std::string>().find("sweep"), std::string::npos) << busy.dump();
  const json aborted = fx.call("sweep.abort", json::object());
  ASSERT_TRUE(aborted.contains("result")) << aborted.dump();
  fx.engine.join();
  const json got = fx.call("run.get", {{"id", ok["result"]["run_id"]}});
  ASSERT_TRUE(got.contains("result")) << got.dump();
  EXPECT_EQ(got["result"]["state"], "aborted") << "the refused start must not have replaced the running sweep";
}

TEST(Api, StartThenStatus) {
  ApiFixture fx;
  const json ok = fx.call("sweep.start", {{"amplitude_mm", 0.026}, {"frequencies_hz", {120, 160}}, {"dwell_s", 0.5}});
  ASSERT_TRUE(ok.contains("result")) << ok.dump();
  const std::string id = ok["result"]["run_id"];
  fx.engine.join();
  const json got = fx.call("run.get", {{"id", id}});
  ASSERT_TRUE(got.contains("result")) << got.dump();
  EXPECT_EQ(got["result"]["state"], "complete");
  EXPECT_EQ(got["result"]["points"].size(), 2u);
  // rig.status answers from the supervisor's cache, refreshed when the run has closed.
  json rig;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  do {
    rig = fx.call("rig.status", json::object());
  } while ((rig["result"]["shaker"].value("output_on", true) || rig["result"]["state"] != "idle") &&
           std::chrono::steady_clock::now() < until);
  EXPECT_FALSE(rig["result"]["shaker"]["output_on"].get<bool>()) << rig.dump();
  EXPECT_EQ(rig["result"]["state"], "idle");
}

TEST(Api, DiscoverListsEveryMethod) {
  ApiFixture fx;
  const json doc = fx.call("rpc.discover", json::object());
  std::set<std::string> names;
  for (const auto& m : doc["result"]["methods"]) names.insert(m["name"]);
  for (const char* m : {"rig.status", "rig.reset", "sweep.start", "sweep.status", "sweep.abort", "sweep.pause",
                        "sweep.resume", "run.list", "run.get"}) {
    EXPECT_TRUE(names.count(m)) << m;
  }
}
