// A driver's own account of a failure (the instrument, its endpoint, the command, what the
// device said, the calibration table's range) reaches the point's message, the run's message,
// the run file and the notifications unchanged, through the real drivers on the wire rig.
#include <gtest/gtest.h>

#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/daemon/wire_rig.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/scene.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

// The wire rig of scenes/wire-glass.toml, with extra scene text (faults, calibration).
std::string wire_scene(const std::string& extra, const std::string& gain = "[[10.0, 0.012], [2000.0, 0.004]]") {
  return "[scene]\nname = 'detail'\nmodel = 'surrogate'\ntransport = 'wire'\nseed = 3\n"
         "[material]\nname = 'glass'\n"
         "[shaker]\nmax_amplitude_mm = 0.2\nmax_frequency_hz = 2000\n"
         "[wire]\nshaker_gain = " + gain + "\nlaser_range_mm = 10\nlaser_reference_mm = 5\n" + extra;
}

struct Notification {
  std::string method;
  json params;
};

// One sweep of one point on a rig; keeps what the engine told the client and the run file.
struct FailedSweep {
  std::filesystem::path dir;
  std::unique_ptr<hal::Rig> rig;
  std::unique_ptr<RunStore> store;
  std::mutex m;
  std::vector<Notification> notes;
  json status, file;

  FailedSweep(const std::string& name, std::unique_ptr<hal::Rig> r, double f_hz, double a_mm) : rig(std::move(r)) {
    dir = std::filesystem::temp_directory_path() / ("rheovane-detail-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    store = std::make_unique<RunStore>(dir);
    SweepEngine engine(*rig, *store, "detail", [this](const std::string& method, const json& params) {
      std::lock_guard lock(m);
      notes.push_back({method, params});
    });
    SweepPlan plan;
    plan.amplitude_m = a_mm * 1e-3;
    plan.frequencies_hz = {f_hz};
    plan.settle_s = 0.2;
    plan.dwell_s = 0.5;
    const auto id = engine.start(plan, {"tester", "in-process"});
    if (!id) throw std::runtime_error("sweep did not start");
    engine.join();
    status = engine.status();
    file = store->load(*id).value_or(json());
  }
  ~FailedSweep() { std::filesystem::remove_all(dir); }

  // The point message of the "sweep.progress" notification.
  std::string progress_message() {
    std::lock_guard lock(m);
    for (const auto& n : notes)
      if (n.method == "sweep.progress") return n.params["point"]["message"].get<std::string>();
    return "<no sweep.progress>";
  }
};

// Every place the client or a later reader finds the failure carries `detail` whole.
void expect_everywhere(FailedSweep& s, const std::vector<std::string>& details) {
  ASSERT_EQ(s.status["run"]["state"], "failed") << s.status.dump(2);
  ASSERT_TRUE(s.file.is_object()) << "no run file";
  ASSERT_EQ(s.file["points"].size(), 1u) << s.file.dump(2);
  const std::string point = s.file["points"][0]["message"].get<std::string>();
  const std::string run = s.file["message"].get<std::string>();
  const std::string live = s.status["run"]["message"].get<std::string>();
  const std::string note = s.progress_message();
  for (const std::string& d : details) {
    EXPECT_NE(point.find(d), std::string::npos) << "point message in the run file: " << point << "\nwanted: " << d;
    EXPECT_NE(run.find(d), std::string::npos) << "run message in the run file: " << run << "\nwanted: " << d;
    EXPECT_NE(live.find(d), std::string::npos) << "sweep.status: " << live << "\nwanted: " << d;
    EXPECT_NE(note.find(d), std::string::npos) << "sweep.progress: " << note << "\nwanted: " << d;
  }
  EXPECT_EQ(s.file["points"][0]["status"], "failed");
  EXPECT_EQ(point.find("failed (error)"), std::string::npos) << point;
}

TEST(DriverDetail, GeneratorScpiErrorReachesTheRunFile) {
  const std::string extra =
      "[faults.shaker]\nerror_on = '[SOURce#]:FREQuency'\nerror_code = -221\nerror_message = 'Settings conflict'\n";
  FailedSweep s("fg-scpi", make_wire_emulated_rig(sim::parse_scene(wire_scene(extra), "detail.toml")), 100.0, 0.02);
  const std::string endpoint = s.rig->shaker().endpoint();
  expect_everywhere(s, {s.rig->shaker().name(), endpoint, ":SOUR1:FREQ 100", "-221,\"Settings conflict\"",
                        "set sine 100 Hz, 0.02 mm"});
  hal::ShakerReadback sh;
  ASSERT_TRUE(s.rig->shaker().readback(sh).ok());
  EXPECT_FALSE(sh.output_on);
}

TEST(DriverDetail, GeneratorCalibrationRangeReachesTheRunFile) {
  FailedSweep s("fg-cal", make_wire_emulated_rig(sim::parse_scene(wire_scene("", "[[50.0, 0.012], [400.0, 0.004]]"),
                                                                  "detail.toml")),
                600.0, 0.01);
  expect_everywhere(s, {s.rig->shaker().name(), s.rig->shaker().endpoint(),
                        "no calibration at 600 Hz (table covers 50-400 Hz)"});
}

TEST(DriverDetail, SupplyScpiErrorReachesTheRunFile) {
  const std::string extra =
      "[faults.supply]\nerror_on = '[SOURce#]:VOLTage'\nerror_code = -222\nerror_message = 'Data out of range'\n";
  FailedSweep s("psu-scpi", make_wire_emulated_rig(sim::parse_scene(wire_scene(extra), "detail.toml")), 100.0, 0.02);
  expect_everywhere(s, {s.rig->motor().name(), s.rig->motor().endpoint(), ":SOUR1:VOLT 3",
                        "-222,\"Data out of range\"", "set voltage 3 V"});
  hal::MotorReadback mo;
  ASSERT_TRUE(s.rig->motor().measure(mo).ok());
  EXPECT_FALSE(mo.output_on);
}

TEST(DriverDetail, SurrogateRefusalReachesTheRunFile) {
  auto rig = sim::make_virtual_rig(
      sim::parse_scene("[scene]\nmodel = 'surrogate'\n[shaker]\nmax_amplitude_mm = 0.05\n", "detail.toml"));
  FailedSweep s("surrogate", std::move(rig), 50.0, 0.08);
  expect_everywhere(s, {"virtual shaker (surrogate) at inproc://surrogate/shaker", "A = 0.08 mm",
                        "0 < A <= 0.05 mm"});
}

}  // namespace
