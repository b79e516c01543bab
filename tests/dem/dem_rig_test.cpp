// The DEM-backed virtual rig through the HAL: the simulation clock advances the DEM, the sensors
// deliver theta(t) at 500 Hz and Delta Z(t) at 1500 Hz of simulated time, the shaker and the motor
// act on the model; and the shipped DEM scene files build.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "rheovane/dem/dem_rig.hpp"
#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

using namespace rheovane;

namespace {

toml::table small_rig() {
  toml::table t = toml::parse_file(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/dem-rig-quick.toml");
  dem::apply_override(t, "rig.grains=400");
  dem::apply_override(t, "run.settle_time=0.05");
  return t;
}

std::vector<hal::Sample> drain(hal::SampleStream& s) {
  std::vector<hal::Sample> all;
  std::array<hal::Sample, 256> buf{};
  while (true) {
    const hal::ReadResult r = s.read(buf);
    all.insert(all.end(), buf.begin(), buf.begin() + r.count);
    if (!r.more) break;
  }
  return all;
}

}  // namespace

TEST(DemRig, ASceneKeyNothingReadsIsRefusedWithTheKeyNamed) {
  toml::table t = small_rig();
  dem::apply_override(t, "sensors.angle_rate=400");  // the key is angle_rate_hz
  try {
    (void)dem::make_dem_rig(t, 1, 0.0);
    FAIL() << "a misspelt key must not be ignored";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'sensors.angle_rate'"), std::string::npos) << e.what();
  }
}

TEST(DemRig, ClockAdvancesTheModelAndSensorsSampleAtTheirRates) {
  auto rig = dem::make_dem_rig(small_rig(), 1, 0.0);
  EXPECT_TRUE(rig->clock().is_simulated());
  rig->clock().wait_until(0.1);
  EXPECT_DOUBLE_EQ(rig->clock().now_s(), 0.1);
  const auto theta = drain(rig->angle());
  const auto dz = drain(rig->displacement());
  EXPECT_NEAR(static_cast<double>(theta.size()), 0.1 * 500.0, 2.0);
  EXPECT_NEAR(static_cast<double>(dz.size()), 0.1 * 1500.0, 2.0);
  for (std::size_t k = 1; k < theta.size(); ++k) {
    EXPECT_GT(theta[k].t_s, theta[k - 1].t_s);
    EXPECT_TRUE(theta[k].valid);
    EXPECT_TRUE(std::isfinite(theta[k].value));
  }
  for (const hal::Sample& s : dz) EXPECT_LT(std::fabs(s.value), 4e-3);  // plate moves less than a grain
  EXPECT_EQ(rig->angle().nominal_rate_hz(), 500.0);
}

TEST(DemRig, MotorTorqueTurnsTheVaneAndShakerReadsBack) {
  auto rig = dem::make_dem_rig(small_rig(), 1, 0.0);
  // Twice the detachment acceleration (A (2 pi f)^2 = 2.1 g): the bed is fluid enough to let the vane turn.
  ASSERT_EQ(rig->shaker().set_sine(100.0, 5.3e-5), hal::Status::ok);
  hal::ShakerReadback rb;
  ASSERT_EQ(rig->shaker().readback(rb), hal::Status::ok);
  EXPECT_DOUBLE_EQ(rb.frequency_hz, 100.0);
  EXPECT_DOUBLE_EQ(rb.amplitude_m, 5.3e-5);
  EXPECT_TRUE(rb.output_on);
  rig->clock().wait_until(0.05);
  auto before = drain(rig->angle());
  ASSERT_FALSE(before.empty());
  ASSERT_EQ(rig->motor().set_voltage(3.0), hal::Status::ok);
  ASSERT_EQ(rig->motor().set_output(true), hal::Status::ok);
  hal::MotorReadback m;
  rig->motor().measure(m);
  EXPECT_GT(m.current_a, 0.0);
  rig->clock().wait_until(0.15);
  auto after = drain(rig->angle());
  ASSERT_FALSE(after.empty());
  // 6e-3 N m on a shallowly buried vane: it turns forward.
  EXPECT_GT(after.back().value - before.back().value, 1e-3);
  EXPECT_EQ(rig->shaker().off(), hal::Status::ok);
  EXPECT_TRUE(rig->safe_off_all().ok());
}

TEST(DemScenes, ShippedSceneFilesBuild) {
  for (const char* name : {"dem-seed-box.toml", "dem-rig-steel.toml", "dem-rig-quick.toml"}) {
    toml::table t = toml::parse_file(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/" + name);
    dem::apply_override(t, "box.grains=50");
    dem::apply_override(t, "rig.grains=200");
    dem::DemScene s = dem::build_dem_scene(t, 1);
    EXPECT_GT(s.system->grain_count(), 0u) << name;
    s.system->run(10);
  }
}

TEST(DemRig, AStoppedModelKeepsTimeAndFlagsItsSamplesInvalid) {
  auto rig = dem::make_dem_rig(small_rig(), 1, 0.0);
  // 1 mm at 20 kHz: the floor moves at 125 m/s, grains are flung faster than the skin allows.
  ASSERT_EQ(rig->shaker().set_sine(2.0e4, 1.0e-3), hal::Status::ok);
  rig->clock().wait_until(0.05);
  EXPECT_DOUBLE_EQ(rig->clock().now_s(), 0.05);
  const auto theta = drain(rig->angle());
  ASSERT_FALSE(theta.empty());
  EXPECT_FALSE(theta.back().valid);
  EXPECT_NE(rig->description().find("STOPPED"), std::string::npos) << rig->description();
  const hal::Outcome o = rig->shaker().set_sine(100.0, 1e-5);
  EXPECT_EQ(o, hal::Status::error);
  // The refusal says which instrument, that the model stopped, and the model's own reason.
  EXPECT_NE(o.message.find("shaker (DEM container drive) at dem://container"), std::string::npos) << o;
  EXPECT_NE(o.message.find("the DEM model has stopped ("), std::string::npos) << o;
  const std::string d = rig->description();
  const std::string reason = d.substr(d.find("STOPPED: ") + 9);
  EXPECT_NE(o.message.find(reason), std::string::npos) << o << "\nreason: " << reason;
}

TEST(DemRig, TheLedgerClosesAcrossLettingTheTopPlateGo) {
  // The rig's top plate is held while the grains settle, then put on them and let go: its potential
  // energy enters the system then. That is work done on the system (by the hand that places it), and
  // the ledger books it as injected; before, the residual of every rig run was the plate's energy.
  toml::table t = small_rig();
  dem::apply_override(t, "run.settle_time=0.1");
  dem::DemScene s = dem::build_dem_scene(t, 2);
  dem::settle_and_start_drive(s);
  s.system->run(static_cast<std::uint64_t>(0.05 / s.system->config().dt));
  const dem::EnergyLedger l = s.system->ledger();
  const double turned_over = std::fabs(l.injected) + l.dissipated_boundary + l.dissipated_bulk;
  ASSERT_GT(l.dissipated_bulk, 0.0);
  EXPECT_LT(std::fabs(l.residual()), 0.02 * turned_over)
      << "injected " << l.injected << ", dissipated " << l.dissipated_boundary + l.dissipated_bulk
      << ", energy change " << l.energy - l.energy_start;
}
