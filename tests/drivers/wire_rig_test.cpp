// The daemon's wire emulation end to end through the real drivers: the surrogate rig behind
// virtual instruments on TCP, a pty and the CAN stand-in; setpoints go out as SCPI, theta
// comes back as CiA 406 PDOs and Delta Z as ILD1402 frames, stamped on the rig's clock.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <thread>

#include "rheovane/daemon/wire_rig.hpp"
#include "rheovane/sim/scene.hpp"

using namespace rheovane;
using namespace std::chrono_literals;

namespace {

std::vector<hal::Sample> drain_for(hal::SampleStream& s, std::chrono::milliseconds d, hal::Clock& clock) {
  std::vector<hal::Sample> out;
  std::array<hal::Sample, 512> buf{};
  double end = clock.now_s() + std::chrono::duration<double>(d).count();
  while (clock.now_s() < end) {
    auto r = s.read(buf);
    out.insert(out.end(), buf.begin(), buf.begin() + r.count);
    clock.wait_until(clock.now_s() + 0.005);
  }
  return out;
}

TEST(WireRig, SweepStepThroughRealDriversAndTransports) {
  auto scene = sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/wire-glass.toml");
  std::unique_ptr<hal::Rig> rig;
  ASSERT_NO_THROW(rig = daemon::make_wire_emulated_rig(scene));
  EXPECT_NE(rig->description().find("tcp://127.0.0.1:"), std::string::npos) << rig->description();
  EXPECT_FALSE(rig->clock().is_simulated());

  ASSERT_EQ(rig->motor().set_current_limit(0.5), hal::Status::ok);
  ASSERT_EQ(rig->motor().set_voltage(3.0), hal::Status::ok);
  ASSERT_EQ(rig->motor().set_output(true), hal::Status::ok);
  ASSERT_EQ(rig->shaker().set_sine(100.0, 0.05e-3), hal::Status::ok);
  hal::ShakerReadback sb;
  ASSERT_EQ(rig->shaker().readback(sb), hal::Status::ok);
  EXPECT_TRUE(sb.output_on);
  EXPECT_NEAR(sb.amplitude_m, 0.05e-3, 1e-12);

  drain_for(rig->angle(), 100ms, rig->clock());
  drain_for(rig->displacement(), 1ms, rig->clock());
  double t0 = rig->clock().now_s();
  auto theta = drain_for(rig->angle(), 500ms, rig->clock());
  auto dz = drain_for(rig->displacement(), 1ms, rig->clock());
  double t1 = rig->clock().now_s();
  ASSERT_GT(theta.size(), 100u);
  ASSERT_GT(dz.size(), 500u);
  for (const auto* s : {&theta, &dz}) {
    EXPECT_GE(s->front().t_s, t0 - 0.7);  // stamps are on the rig clock's timebase
    EXPECT_LE(s->back().t_s, t1 + 1e-6);
  }
  double mean = 0, rms = 0;
  std::size_t n = 0;
  for (const auto& x : dz)
    if (x.valid) mean += x.value, ++n;
  ASSERT_GT(n, dz.size() * 9 / 10);
  mean /= static_cast<double>(n);
  for (const auto& x : dz)
    if (x.valid) rms += (x.value - mean) * (x.value - mean);
  rms = std::sqrt(rms / static_cast<double>(n));  // about the plate's rest position
  // A sine of amplitude A has RMS A/sqrt(2): 3.54e-5 m for 0.05 mm. Measured 4.0e-5 (+13 %) with
  // the machine at load 12 (the stamps of a starved stream spread the samples unevenly over the
  // sine); the 25 % window still fails a doubled amplitude (the generator left at LOAD 50 ohm
  // instead of INF) or a plate that does not follow the drive, where the old 1e-6..1e-3 did not.
  EXPECT_NEAR(rms, 0.05e-3 / std::sqrt(2.0), 0.25 * 0.05e-3 / std::sqrt(2.0));

  hal::Outcome o = rig->safe_off_all();
  EXPECT_TRUE(o.ok()) << o.message;
  ASSERT_EQ(rig->shaker().readback(sb), hal::Status::ok);
  EXPECT_FALSE(sb.output_on);
}

TEST(WireRig, SceneFaultsReachTheDriversAsFlaggedSamples) {
  auto scene = sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/wire-faults.toml");
  std::unique_ptr<hal::Rig> rig;
  ASSERT_NO_THROW(rig = daemon::make_wire_emulated_rig(scene));
  ASSERT_EQ(rig->shaker().set_sine(50.0, 0.02e-3), hal::Status::ok);  // slow replies, inside the deadline
  drain_for(rig->displacement(), 100ms, rig->clock());
  auto dz = drain_for(rig->displacement(), 400ms, rig->clock());
  auto theta = drain_for(rig->angle(), 1ms, rig->clock());
  ASSERT_GT(dz.size(), 300u);
  auto flagged = std::count_if(dz.begin(), dz.end(), [](const hal::Sample& x) { return !x.valid; });
  EXPECT_NEAR(static_cast<double>(flagged) / static_cast<double>(dz.size()), 0.01, 0.006);  // every 100th
  EXPECT_GT(theta.size(), 100u);  // 1 % of PDOs lost, the rest arrive
  EXPECT_TRUE(rig->safe_off_all().ok());
}

}  // namespace
