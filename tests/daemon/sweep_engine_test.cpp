#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <numbers>
#include <thread>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

struct Fixture {
  std::filesystem::path dir;
  std::unique_ptr<hal::Rig> rig;
  std::unique_ptr<RunStore> store;
  std::mutex m;
  std::vector<std::string> notifications;
  std::unique_ptr<SweepEngine> engine;

  explicit Fixture(const std::string& name, const std::string& scene_text = "") {
    dir = std::filesystem::temp_directory_path() / ("rheovane-sweep-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    const auto scene = scene_text.empty()
                           ? sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-steel.toml")
                           : sim::parse_scene(scene_text, "test.toml");
    rig = sim::make_virtual_rig(scene);
    store = std::make_unique<RunStore>(dir);
    engine = std::make_unique<SweepEngine>(*rig, *store, "test-scene", [this](const std::string& method, const json&) {
      std::lock_guard lock(m);
      notifications.push_back(method);
    });
  }
  ~Fixture() {
    engine.reset();
    std::filesystem::remove_all(dir);
  }
};

SweepPlan plan_for(double a_mm, double f_lo, double f_hi, double step) {
  SweepPlan p;
  p.amplitude_m = a_mm * 1e-3;
  for (double f = f_lo; f <= f_hi + 1e-9; f += step) p.frequencies_hz.push_back(f);
  p.dwell_s = 2.0;
  p.settle_s = 1.0;
  return p;
}

}  // namespace

TEST(SweepEngine, FindsF1NearTheoryAndLeavesTheRigSafe) {
  Fixture fx("f1");
  const SweepPlan plan = plan_for(0.026, 60, 200, 4);
  ASSERT_TRUE(fx.engine->start(plan, {"tester", "in-process"}));
  fx.engine->join();
  const json st = fx.engine->status();
  ASSERT_EQ(st["run"]["state"], "complete") << st.dump();
  const double f1 = st["run"]["transitions"]["f1_hz"].get<double>();
  const double theory = std::sqrt(9.81 / 0.026e-3) / (2 * std::numbers::pi);
  EXPECT_NEAR(f1, theory, 0.05 * theory);
  hal::ShakerReadback sh;
  hal::MotorReadback mo;
  fx.rig->shaker().readback(sh);
  fx.rig->motor().measure(mo);
  EXPECT_FALSE(sh.output_on);
  EXPECT_FALSE(mo.output_on);
  EXPECT_EQ(fx.store->list().size(), 1u);
  std::lock_guard lock(fx.m);
  EXPECT_EQ(fx.notifications.front(), "sweep.started");
  EXPECT_EQ(fx.notifications.back(), "sweep.finished");
  EXPECT_EQ(std::count(fx.notifications.begin(), fx.notifications.end(), "sweep.progress"),
            static_cast<long>(plan.frequencies_hz.size()));
}

TEST(SweepEngine, OnlyOneSweepAtATime) {
  Fixture fx("busy", "[scene]\nmodel='surrogate'\npace=1.0\n");
  SweepPlan plan = plan_for(0.026, 100, 110, 10);
  ASSERT_TRUE(fx.engine->start(plan, {"a", "in-process"}));
  EXPECT_FALSE(fx.engine->start(plan, {"b", "in-process"}));
  EXPECT_TRUE(fx.engine->abort());
  fx.engine->join();
}

TEST(SweepEngine, AbortStopsPromptlyAndClosesTheFileAsAborted) {
  // pace = 1: real time, so the sweep is still running when we abort it.
  Fixture fx("abort", "[scene]\nmodel='surrogate'\npace=1.0\n");
  SweepPlan plan = plan_for(0.026, 100, 300, 10);
  ASSERT_TRUE(fx.engine->start(plan, {"a", "in-process"}));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(fx.engine->abort());
  fx.engine->join();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  const json st = fx.engine->status();
  EXPECT_EQ(st["run"]["state"], "aborted");
  const auto runs = fx.store->list();
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["state"], "aborted");
  hal::ShakerReadback sh;
  fx.rig->shaker().readback(sh);
  EXPECT_FALSE(sh.output_on);
  EXPECT_FALSE(fx.engine->abort()) << "nothing left to abort";
}

TEST(SweepEngine, RejectedSetpointFailsTheRunSafely) {
  // The virtual shaker's own limit (0.05 mm) is tighter than the plan: the instrument refuses.
  Fixture fx("refuse", "[scene]\nmodel='surrogate'\n[shaker]\nmax_amplitude_mm = 0.05\n");
  SweepPlan plan = plan_for(0.08, 50, 60, 10);
  ASSERT_TRUE(fx.engine->start(plan, {"a", "in-process"}));
  fx.engine->join();
  const json st = fx.engine->status();
  EXPECT_EQ(st["run"]["state"], "failed");
  EXPECT_NE(st["run"]["message"].get<std::string>().find("set sine"), std::string::npos) << st.dump();
  hal::ShakerReadback sh;
  fx.rig->shaker().readback(sh);
  EXPECT_FALSE(sh.output_on);
}

TEST(SweepEngine, FlaggedSamplesAreCountedNotDropped) {
  Fixture fx("flags", "[scene]\nmodel='surrogate'\n[faults]\ninvalid_angle_probability = 0.1\ninvalid_laser_probability = 0.05\n");
  SweepPlan plan = plan_for(0.026, 150, 150, 10);
  ASSERT_TRUE(fx.engine->start(plan, {"a", "in-process"}));
  fx.engine->join();
  const json st = fx.engine->status();
  ASSERT_EQ(st["run"]["state"], "complete");
  const json& p = st["run"]["points"][0];
  EXPECT_GT(p["invalid_theta"].get<int>(), 10);
  EXPECT_GT(p["invalid_dz"].get<int>(), 50);
  EXPECT_EQ(p["theta_samples"].get<int>(), 400);
  EXPECT_TRUE(p["omega_rad_s"].is_number());
}
