#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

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

// Each rig limit at its exact boundary: the limit itself is accepted, the next double beyond it
// refused, naming the parameter (an off-by-one in a comparison, < for <=, fails one side).
TEST(Limits, EachLimitAcceptsItsBoundaryAndRefusesTheNextValueBeyond) {
  RigLimits l;
  l.max_acceleration_m_s2 = 1e9;  // out of the way, but for its own case below
  struct Case {
    const char* parameter;
    std::function<void(SweepPlan&, bool beyond)> set;
  };
  const auto up = [](double x) { return std::nextafter(x, 1e300); };
  const auto down = [](double x) { return std::nextafter(x, -1e300); };
  const std::vector<Case> cases = {
      {"amplitude_mm", [&](SweepPlan& p, bool b) { p.amplitude_m = b ? up(l.max_amplitude_m) : l.max_amplitude_m; }},
      {"amplitude_mm", [&](SweepPlan& p, bool b) { p.amplitude_m = b ? down(l.min_amplitude_m) : l.min_amplitude_m; }},
      {"frequencies_hz",
       [&](SweepPlan& p, bool b) { p.frequencies_hz = {b ? up(l.max_frequency_hz) : l.max_frequency_hz}; }},
      {"frequencies_hz",
       [&](SweepPlan& p, bool b) { p.frequencies_hz = {b ? down(l.min_frequency_hz) : l.min_frequency_hz}; }},
      {"dwell_s", [&](SweepPlan& p, bool b) { p.dwell_s = b ? up(l.max_dwell_s) : l.max_dwell_s; }},
      {"settle_s", [&](SweepPlan& p, bool b) { p.settle_s = b ? up(l.max_settle_s) : l.max_settle_s; }},
      {"repeats", [&](SweepPlan& p, bool b) { p.repeats = b ? l.max_repeats + 1 : l.max_repeats; }},
      {"motor_voltage_v",
       [&](SweepPlan& p, bool b) { p.motor_voltage_v = b ? up(l.max_motor_voltage_v) : l.max_motor_voltage_v; }},
      {"motor_current_limit_a", [&](SweepPlan& p, bool b) {
         p.motor_current_limit_a = b ? up(l.max_motor_current_a) : l.max_motor_current_a;
       }},
  };
  for (const auto& c : cases) {
    for (bool beyond : {false, true}) {
      SweepPlan p = good_plan();
      p.frequencies_hz = {100};
      p.dwell_s = 1;
      p.settle_s = 0;
      p.repeats = 1;
      c.set(p, beyond);
      const auto v = check_plan(p, l);
      if (!beyond) {
        EXPECT_TRUE(v.empty()) << c.parameter << " at its limit refused: " << (v.empty() ? "" : v[0].message);
      } else {
        EXPECT_TRUE(names(v, c.parameter)) << c.parameter << " just beyond its limit accepted";
      }
    }
  }
}

TEST(Limits, AccelerationAtTheLimitIsAcceptedAndJustAboveRefused) {
  SweepPlan p = good_plan();
  p.frequencies_hz = {400};
  const double accel = p.amplitude_m * std::pow(2.0 * std::numbers::pi * 400.0, 2.0);  // 164 m/s^2
  RigLimits l;
  l.max_acceleration_m_s2 = accel;
  EXPECT_TRUE(check_plan(p, l).empty());
  l.max_acceleration_m_s2 = std::nextafter(accel, 0.0);
  const auto v = check_plan(p, l);
  ASSERT_TRUE(names(v, "frequencies_hz"));
  EXPECT_NE(v[0].message.find("acceleration"), std::string::npos) << v[0].message;
}

TEST(Limits, PlanSizeAndDurationAtTheirLimits) {
  RigLimits l;
  l.max_points = 4;
  SweepPlan p = good_plan();
  p.frequencies_hz = {50, 60, 70, 80};
  p.settle_s = 0;
  p.dwell_s = 900;  // 4 x 900 s = 1 h
  l.max_run_hours = 1.0;
  EXPECT_TRUE(check_plan(p, l).empty());
  p.frequencies_hz.push_back(90);
  EXPECT_TRUE(names(check_plan(p, l), "frequencies_hz")) << "five points above max_points = 4";
  p.frequencies_hz.pop_back();
  p.dwell_s = std::nextafter(900.0, 1e9);
  EXPECT_FALSE(check_plan(p, l).empty()) << "just over max_run_hours accepted";
}
