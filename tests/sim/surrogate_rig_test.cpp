#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/peaks.hpp"
#include "rheovane/analysis/welch.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/scene.hpp"

using namespace rheovane;

namespace {

struct Record {
  analysis::Series theta, dz;
};

std::unique_ptr<hal::Rig> steel_rig() {
  return sim::make_virtual_rig(sim::load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-steel.toml"));
}

void drain(hal::SampleStream& s, analysis::Series& out) {
  std::array<hal::Sample, 1024> buf;
  for (;;) {
    auto r = s.read(buf);
    for (std::uint32_t i = 0; i < r.count; ++i) {
      out.t.push_back(buf[i].t_s);
      out.v.push_back(buf[i].value);
      out.valid.push_back(buf[i].valid);
    }
    if (!r.more) break;
  }
}

Record run_point(hal::Rig& rig, double f, double a, double settle, double dwell) {
  EXPECT_EQ(rig.shaker().set_sine(f, a), hal::Status::ok);
  EXPECT_EQ(rig.motor().set_voltage(3.0), hal::Status::ok);
  EXPECT_EQ(rig.motor().set_output(true), hal::Status::ok);
  Record rec;
  rig.clock().wait_until(rig.clock().now_s() + settle);
  drain(rig.angle(), rec.theta);
  drain(rig.displacement(), rec.dz);
  rec = {};
  rig.clock().wait_until(rig.clock().now_s() + dwell);
  drain(rig.angle(), rec.theta);
  drain(rig.displacement(), rec.dz);
  return rec;
}

}  // namespace

TEST(SurrogateRig, SamplesAreTimestampedOnTheirGridsAndOrdered) {
  auto rig = steel_rig();
  const Record r = run_point(*rig, 200, 0.026e-3, 1.0, 2.0);
  ASSERT_NEAR(static_cast<double>(r.theta.size()), 400, 2);
  ASSERT_NEAR(static_cast<double>(r.dz.size()), 3000, 2);
  for (std::size_t i = 1; i < r.dz.size(); ++i) ASSERT_NEAR(r.dz.t[i] - r.dz.t[i - 1], 1.0 / 1500, 1e-9);
  for (std::size_t i = 1; i < r.theta.size(); ++i) ASSERT_GT(r.theta.t[i], r.theta.t[i - 1]);
}

TEST(SurrogateRig, EncoderIsQuantised) {
  auto rig = steel_rig();
  const Record r = run_point(*rig, 200, 0.026e-3, 1.0, 1.0);
  const double step = rig->angle().resolution_rad();
  for (double v : r.theta.v) ASSERT_NEAR(std::remainder(v, step), 0.0, 1e-9);
}

TEST(SurrogateRig, VaneStillBelowOnsetAndMovingAbove) {
  auto rig = steel_rig();
  const double a = 0.026e-3;  // f1 = 97.7 Hz
  const auto still = analysis::estimate_omega(run_point(*rig, 60, a, 2.0, 2.0).theta);
  ASSERT_TRUE(still.ok);
  EXPECT_NEAR(still.omega_rad_s, 0.0, 1e-3);
  const auto moving = analysis::estimate_omega(run_point(*rig, 180, a, 2.0, 4.0).theta);
  ASSERT_TRUE(moving.ok);
  EXPECT_NEAR(moving.omega_rad_s, 4.66 * 0.026, 0.15 * 4.66 * 0.026);
  EXPECT_GT(moving.stderr_rad_s, 0.0);
}

TEST(SurrogateRig, SubharmonicsOnlyInTheFluidizedBand) {
  auto rig = steel_rig();
  const double a = 0.026e-3;
  analysis::WelchOptions o;
  o.fs = 1500;
  o.nperseg = 1024;
  auto pdi = [&](double f) {
    const Record r = run_point(*rig, f, a, 2.0, 4.0);
    std::vector<double> mm(r.dz.v.begin(), r.dz.v.end());
    for (double& x : mm) x *= 1e3;
    return analysis::find_drive_peaks(analysis::welch(mm, o), f).period_doubling_index;
  };
  const double frictional = pdi(60), fluidized = pdi(170);
  EXPECT_LT(frictional, 0.05);
  EXPECT_GT(fluidized, 10 * std::max(frictional, 1e-4));
}

TEST(SurrogateRig, ShakerRefusesOutOfRangeAndSafeOffStopsEverything) {
  auto rig = steel_rig();
  EXPECT_EQ(rig->shaker().set_sine(-5, 0.026e-3), hal::Status::out_of_range);
  EXPECT_EQ(rig->shaker().set_sine(100, 5e-3), hal::Status::out_of_range);
  ASSERT_EQ(rig->shaker().set_sine(100, 0.026e-3), hal::Status::ok);
  ASSERT_EQ(rig->motor().set_output(true), hal::Status::ok);
  EXPECT_TRUE(rig->safe_off_all().ok());
  hal::ShakerReadback sh;
  hal::MotorReadback mo;
  rig->shaker().readback(sh);
  rig->motor().measure(mo);
  EXPECT_FALSE(sh.output_on);
  EXPECT_FALSE(mo.output_on);
}

TEST(SurrogateRig, SameSeedSameRecord) {
  auto a = steel_rig();
  auto b = steel_rig();
  const Record ra = run_point(*a, 150, 0.026e-3, 0.5, 1.0);
  const Record rb = run_point(*b, 150, 0.026e-3, 0.5, 1.0);
  EXPECT_EQ(ra.theta.v, rb.theta.v);
  EXPECT_EQ(ra.dz.v, rb.dz.v);
}
