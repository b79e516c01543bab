#include <gtest/gtest.h>

#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/limits.hpp"

using namespace rheovane::daemon;

namespace {
SweepPlan good_plan() {
  SweepPlan p;
  p.amplitude_m = 0.026e-3;
  p.frequencies_hz = {30, 100, 700};
  return p;
}
bool names(const std::vector<LimitViolation>& v, const std::string& param) {
  for (const auto& x : v)
    if (x.parameter == param) return true;
  return false;
}
}  // namespace

TEST(Limits, TheSeedsSweepIsAllowed) { EXPECT_TRUE(check_plan(good_plan(), RigLimits{}).empty()); }

TEST(Limits, EachViolationNamesItsParameter) {
  RigLimits l;
  SweepPlan p = good_plan();
  p.amplitude_m = 5e-3;
  EXPECT_TRUE(names(check_plan(p, l), "amplitude_mm"));
  p = good_plan();
  p.frequencies_hz = {0.0};
  EXPECT_TRUE(names(check_plan(p, l), "frequencies_hz"));
  p = good_plan();
  p.dwell_s = 0;
  EXPECT_TRUE(names(check_plan(p, l), "dwell_s"));
  p = good_plan();
  p.repeats = 0;
  EXPECT_TRUE(names(check_plan(p, l), "repeats"));
  p = good_plan();
  p.motor_voltage_v = 12;
  EXPECT_TRUE(names(check_plan(p, l), "motor_voltage_v"));
}

TEST(Limits, AccelerationEnvelopeIsEnforced) {
  SweepPlan p = good_plan();
  p.amplitude_m = 0.1e-3;
  p.frequencies_hz = {700};  // 0.1 mm at 700 Hz: 1934 m/s^2
  const auto v = check_plan(p, RigLimits{});
  ASSERT_FALSE(v.empty());
  EXPECT_NE(v[0].message.find("acceleration"), std::string::npos);
}

TEST(Limits, MessageStatesTheAllowedRange) {
  SweepPlan p = good_plan();
  p.amplitude_m = 1e-3;
  const auto v = check_plan(p, RigLimits{});
  ASSERT_FALSE(v.empty());
  EXPECT_NE(v[0].message.find("[0.001, 0.1] mm"), std::string::npos) << v[0].message;
}

// Issue 15 item 7: a range may run downwards; the emulated rig's material is the default and
// another is refused, naming the rig's.
TEST(SweepParams, ARangeRunsDownwardsAndTheEmulatedRigsMaterialIsTheOnlyOne) {
  DaemonConfig c;
  const SweepPlan down = parse_sweep_params({{"amplitude_mm", 0.026}, {"start_hz", 160}, {"stop_hz", 100}, {"step_hz", 20}}, c);
  EXPECT_EQ(down.frequencies_hz, (std::vector<double>{160, 140, 120, 100}));
  const SweepPlan up = parse_sweep_params({{"amplitude_mm", 0.026}, {"start_hz", 30}, {"stop_hz", 700}, {"step_hz", 20}}, c);
  EXPECT_EQ(up.frequencies_hz.back(), 690.0);
  EXPECT_EQ(up.material, "steel");
  c.rig_material = "glass";
  c.rig_material_origin = "scene scenes/surrogate-glass.toml";
  EXPECT_EQ(parse_sweep_params({{"amplitude_mm", 0.026}, {"frequencies_hz", {100}}}, c).material, "glass");
  try {
    parse_sweep_params({{"amplitude_mm", 0.026}, {"frequencies_hz", {100}}, {"material", "steel"}}, c);
    FAIL() << "steel accepted on a glass rig";
  } catch (const rheovane::jsonrpc::RpcError& e) {
    EXPECT_NE(std::string(e.what()).find("the emulated rig holds glass (scene scenes/surrogate-glass.toml)"), std::string::npos)
        << e.what();
  }
}
