// The supervisor's shell on the surrogate rig, in-process: interlock trips from injected faults,
// the latched fault and rig.reset, pause/resume with the point redone, retried lost replies, and
// rig.status answering from its cache while the instruments are busy.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <mutex>
#include <thread>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/supervisor.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/daemon/wire_rig.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/surrogate_faults.hpp"

using namespace rheovane;
using namespace rheovane::daemon;
using namespace std::chrono_literals;

namespace {

struct Fixture {
  std::filesystem::path dir;
  std::unique_ptr<hal::Rig> rig;
  std::unique_ptr<RunStore> store;
  std::mutex m;
  std::vector<std::pair<std::string, json>> notifications;
  std::unique_ptr<SweepEngine> engine;
  std::unique_ptr<Supervisor> supervisor;

  Fixture(const std::string& name, const std::string& scene_text, SupervisorOptions options = {}) {
    dir = std::filesystem::temp_directory_path() / ("rheovane-sup-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    const sim::Scene scene = sim::parse_scene(scene_text, "test.toml");
    // transport = 'wire': the real drivers over the virtual instruments' own byte protocols.
    rig = scene.table.at_path("scene.transport").value_or(std::string()) == "wire"
              ? make_wire_emulated_rig(scene)
              : sim::make_virtual_rig(scene);
    store = std::make_unique<RunStore>(dir);
    auto notify = [this](const std::string& method, const json& params) {
      std::lock_guard lock(m);
      notifications.emplace_back(method, params);
    };
    engine = std::make_unique<SweepEngine>(*rig, *store, "test-scene", notify);
    supervisor = std::make_unique<Supervisor>(*rig, *engine, notify, options,
                                              [this] { return engine->acquisition().monitor(); });
    supervisor->start();
  }
  ~Fixture() {
    supervisor.reset();
    engine.reset();
    std::filesystem::remove_all(dir);
  }

  // Waits (bounded) for the rig to reach `state`; false on timeout.
  bool wait_state(RigState state, std::chrono::milliseconds timeout = 20s) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      if (supervisor->state() == state && !(state == RigState::idle && engine->running())) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }
  bool shaker_on() {
    // Under the instruments' lock, as every reader in the daemon: the supervisor polls the same
    // driver sessions from its own thread (without the lock, the two interleaved in the SCPI line
    // buffer: a heap overflow under ASan, an aborted test now and then).
    std::lock_guard lock(engine->instrument_mutex());
    hal::ShakerReadback sh;
    rig->shaker().readback(sh);
    return sh.output_on;
  }
  std::vector<json> notes(const std::string& method) {
    std::lock_guard lock(m);
    std::vector<json> out;
    for (const auto& [k, v] : notifications) {
      if (k == method) out.push_back(v);
    }
    return out;
  }
};

SweepPlan plan_for(std::vector<double> f, double dwell = 1.0) {
  SweepPlan p;
  p.amplitude_m = 0.026e-3;
  p.frequencies_hz = std::move(f);
  p.dwell_s = dwell;
  p.settle_s = 0.5;
  return p;
}

const char* kSurrogate = "[scene]\nmodel='surrogate'\n";

// The model's faults behind the virtual instruments, through the real drivers.
std::string wire_scene(const std::string& faults) {
  return "[scene]\nname = 'wire-faults'\nmodel = 'surrogate'\ntransport = 'wire'\nseed = 3\n"
         "[material]\nname = 'steel'\n[wire]\nshaker_gain = [[10.0, 0.012], [2000.0, 0.004]]\n"
         "[faults]\n" + faults;
}

// Runs a sweep of 100 Hz points on the wire rig with `faults` until the rig faults; the run.
json wire_fault_run(const std::string& name, const std::string& faults) {
  Fixture fx(name, wire_scene(faults));
  fx.supervisor->start_sweep(plan_for({100, 100, 100, 100, 100, 100, 100, 100}), {"t", "in-process", ""});
  EXPECT_TRUE(fx.wait_state(RigState::faulted, 30s)) << to_string(fx.supervisor->state());
  fx.engine->join();
  EXPECT_FALSE(fx.shaker_on());
  return fx.engine->status()["run"];
}

}  // namespace

TEST(Supervisor, ClimbingMotorCurrentTripsLatchesAndNeedsRigReset) {
  // pace = 1, so that the trip (at about 1.2 s) comes while point 0 is acquiring.
  Fixture fx("current", "[scene]\nmodel='surrogate'\npace=1.0\n[faults]\ncurrent_climb_from_s = 0.8\ncurrent_climb_a_per_s = 2.0\n");
  const std::string id = fx.supervisor->start_sweep(plan_for({100, 120, 140, 160, 180, 200}), {"t", "in-process", "alice"});
  ASSERT_TRUE(fx.wait_state(RigState::faulted));
  fx.engine->join();
  EXPECT_FALSE(fx.shaker_on());
  const json run = fx.engine->status()["run"];
  EXPECT_EQ(run["state"], "faulted") << run.dump();
  EXPECT_EQ(run["fault"]["interlock"], "motor_current") << run.dump();
  EXPECT_GT(run["fault"]["value"].get<double>(), 1.0);
  EXPECT_EQ(run["started_by"], "alice");
  const json last = run["points"].back();
  EXPECT_EQ(last["status"], "faulted") << last.dump();
  EXPECT_NE(last["message"].get<std::string>().find("motor_current"), std::string::npos);
  // The stored run says it too.
  const auto stored = fx.store->load(id);
  ASSERT_TRUE(stored);
  EXPECT_EQ((*stored)["state"], "faulted");
  EXPECT_EQ((*stored)["fault"]["interlock"], "motor_current");

  ASSERT_TRUE(fx.wait_state(RigState::faulted, 1s));
  try {
    fx.supervisor->start_sweep(plan_for({100}), {"t", "in-process", "alice"});
    FAIL() << "a faulted rig started a sweep";
  } catch (const RigRefusal& e) {
    EXPECT_EQ(e.code(), rig_state_error);
    EXPECT_NE(std::string(e.what()).find("motor_current"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rig.reset"), std::string::npos) << e.what();
  }
  const auto states = fx.notes("rig.state");
  ASSERT_FALSE(states.empty());
  bool saw_fault = false;
  for (const auto& s : states) saw_fault |= s["state"] == "faulted" && s["reason"].get<std::string>().find("motor_current") != std::string::npos;
  EXPECT_TRUE(saw_fault);
  // Cleared by hand: the next sweep (fault gone) runs.
  sim::SurrogateFaults none;
  ASSERT_TRUE(sim::set_surrogate_faults(*fx.rig, none));
  fx.supervisor->reset("alice");
  EXPECT_EQ(fx.supervisor->state(), RigState::idle);
  fx.supervisor->start_sweep(plan_for({100}), {"t", "in-process", "alice"});
  ASSERT_TRUE(fx.wait_state(RigState::idle));
  EXPECT_EQ(fx.engine->status()["run"]["state"], "complete");
}

TEST(Supervisor, GeneratorDriftingFromItsSetpointTrips) {
  // pace = 1: at pace = 0 a loaded machine can finish the sweep between two readback polls.
  Fixture fx("drift", "[scene]\nmodel='surrogate'\npace=1.0\n[faults]\ngenerator_drift_from_s = 0.8\ngenerator_drift_hz_per_s = 10.0\n");
  fx.supervisor->start_sweep(plan_for({100, 100, 100, 100, 100, 100}), {"t", "in-process", ""});
  ASSERT_TRUE(fx.wait_state(RigState::faulted));
  fx.engine->join();
  const json run = fx.engine->status()["run"];
  EXPECT_EQ(run["fault"]["interlock"], "generator_setpoint") << run.dump();
  EXPECT_FALSE(fx.shaker_on());
}

TEST(Supervisor, AnUnansweringShakerIsSafedAndTheRunDoesNotComplete) {
  Fixture fx("silent", std::string(kSurrogate) + "[faults]\nshaker_unresponsive_from_s = 2.0\n");
  fx.supervisor->start_sweep(plan_for({100, 110, 120, 130, 140, 150, 160}), {"t", "in-process", ""});
  fx.engine->join();
  const json run = fx.engine->status()["run"];
  EXPECT_TRUE(run["state"] == "faulted" || run["state"] == "failed") << run.dump();
  EXPECT_FALSE(fx.shaker_on()) << "off() reaches the plant even when its answers are lost";
}

TEST(Supervisor, ALaserThatFallsSilentTripsOnLiveData) {
  Fixture fx("laser", std::string(kSurrogate) + "[faults]\nlaser_silent_from_s = 1.2\n");
  fx.supervisor->start_sweep(plan_for({100, 110, 120, 130, 140, 150, 160, 170}), {"t", "in-process", ""});
  ASSERT_TRUE(fx.wait_state(RigState::faulted));
  fx.engine->join();
  const json run = fx.engine->status()["run"];
  EXPECT_EQ(run["fault"]["interlock"], "laser_silent") << run.dump();
  EXPECT_FALSE(fx.shaker_on());
}

TEST(Supervisor, ALaserOutOfRangeForAWhileSuspendsAndTheSweepGoesOnAfterwards) {
  Fixture fx("range", "[scene]\nmodel='surrogate'\npace=1.0\n"
                      "[faults]\nlaser_out_of_range_from_s = 1.0\nlaser_out_of_range_until_s = 1.6\n");
  fx.supervisor->start_sweep(plan_for({100, 120, 140}), {"t", "in-process", ""});
  ASSERT_TRUE(fx.wait_state(RigState::idle, 60s));
  const json run = fx.engine->status()["run"];
  EXPECT_EQ(run["state"], "complete") << run.dump();
  bool suspended = false, resumed = false;
  for (const auto& n : fx.notes("rig.state")) {
    suspended |= n["state"] == "suspended" && n["reason"].get<std::string>().find("laser") != std::string::npos;
    resumed |= n["previous"] == "suspended" && n["state"] == "running";
  }
  EXPECT_TRUE(suspended);
  EXPECT_TRUE(resumed);
  int ok = 0;
  for (const auto& p : run["points"]) ok += p["status"] == "ok";
  EXPECT_EQ(ok, 3) << "every planned point done once the laser was back: " << run.dump();
}

TEST(Supervisor, LostRepliesAreRetriedAndThePointCompletes) {
  Fixture fx("retry", std::string(kSurrogate) + "[faults]\nshaker_lost_replies = 2\n");
  fx.supervisor->start_sweep(plan_for({100, 120}), {"t", "in-process", ""});
  ASSERT_TRUE(fx.wait_state(RigState::idle));
  const json run = fx.engine->status()["run"];
  EXPECT_EQ(run["state"], "complete") << run.dump();
  int retries = 0;
  for (const auto& p : run["points"]) retries += p["retries"].get<int>();
  EXPECT_GE(retries, 1) << run.dump();
  const auto notes = fx.notes("sweep.retry");
  ASSERT_FALSE(notes.empty());
  EXPECT_NE(notes[0]["error"].get<std::string>().find("no reply"), std::string::npos) << notes[0].dump();
}

TEST(Supervisor, PauseNowSwitchesOffAtOnceAndResumeRedoesThePoint) {
  // pace = 1: real time, so the sweep is mid-point when it is paused.
  Fixture fx("pause", "[scene]\nmodel='surrogate'\npace=1.0\n");
  fx.supervisor->start_sweep(plan_for({100, 140}, 0.6), {"t", "in-process", ""});
  ASSERT_TRUE(fx.wait_state(RigState::running, 5s));
  std::this_thread::sleep_for(300ms);
  ASSERT_TRUE(fx.shaker_on());
  const auto t0 = std::chrono::steady_clock::now();
  fx.supervisor->pause(true, "bob");
  EXPECT_EQ(fx.supervisor->state(), RigState::paused);
  while (fx.shaker_on() && std::chrono::steady_clock::now() - t0 < 2s) std::this_thread::sleep_for(1ms);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 200ms) << "pause now must switch the shaker off at once";
  std::this_thread::sleep_for(300ms);
  EXPECT_FALSE(fx.shaker_on()) << "the sweep stays off while paused";
  EXPECT_THROW(fx.supervisor->pause(false, "bob"), RigRefusal);
  fx.supervisor->resume("bob");
  ASSERT_TRUE(fx.wait_state(RigState::idle));
  const json run = fx.engine->status()["run"];
  ASSERT_EQ(run["state"], "complete") << run.dump();
  int ok = 0, discarded = 0;
  for (const auto& p : run["points"]) {
    ok += p["status"] == "ok";
    discarded += p["status"] == "discarded";
  }
  EXPECT_EQ(ok, 2) << run.dump();
  EXPECT_EQ(discarded, 1) << run.dump();
  EXPECT_EQ(run["points"][0]["status"], "discarded");
  EXPECT_EQ(run["points"][1]["frequency_hz"], 100.0) << "the interrupted point is redone first";
  EXPECT_EQ(fx.engine->status()["progress"]["done"], 2);
}

TEST(Supervisor, RigStatusAnswersFromItsCacheWhileTheInstrumentsAreBusy) {
  Fixture fx("cache", kSurrogate);
  std::this_thread::sleep_for(150ms);  // a few polls
  std::unique_lock busy(fx.engine->instrument_mutex());  // as a sweep inside a slow command
  const auto t0 = std::chrono::steady_clock::now();
  const json s = fx.supervisor->status();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 50ms);
  EXPECT_EQ(s["state"], "idle");
  EXPECT_TRUE(s["shaker"].contains("age_s")) << s.dump();
  EXPECT_TRUE(s["shaker"].contains("output_on")) << s.dump();
  EXPECT_EQ(s["interlocks"].size(), interlock_count);
}

// The interlocks over the wire: the model's faults come out of the virtual 33500B's APPL?, the
// supply's MEAS:CURR? and the laser's RS422 stream, and the real drivers carry them to the
// supervisor, as they would from the lab's instruments.
TEST(SupervisorOverTheWire, AGeneratorWhoseOutputDriftsTrips) {
  const json run = wire_fault_run("wire-drift", "generator_drift_from_s = 1.0\ngenerator_drift_hz_per_s = 10.0\n");
  EXPECT_EQ(run["state"], "faulted") << run.dump();
  EXPECT_EQ(run["fault"]["interlock"], "generator_setpoint") << run.dump();
}

TEST(SupervisorOverTheWire, ASupplyWhoseCurrentClimbsTrips) {
  const json run = wire_fault_run("wire-current", "current_climb_from_s = 1.0\ncurrent_climb_a_per_s = 2.0\n");
  EXPECT_EQ(run["fault"]["interlock"], "motor_current") << run.dump();
  EXPECT_GT(run["fault"]["value"].get<double>(), 1.0) << run.dump();
}

TEST(SupervisorOverTheWire, ALaserThatFallsSilentTrips) {
  const json run = wire_fault_run("wire-laser", "laser_silent_from_s = 1.5\n");
  EXPECT_EQ(run["fault"]["interlock"], "laser_silent") << run.dump();
}
