#include <gtest/gtest.h>

#include <filesystem>
#include <mutex>

#include "harness.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"

using namespace acqtest;
using rheovane::daemon::SweepEngine;

namespace {

// Runs one sweep and returns the live.point frames (with their acquisition block).
std::vector<daemon::json> sweep_points(acq::LoopOptions o, std::vector<double> f, double settle_s, double dwell_s,
                                       daemon::json* status = nullptr) {
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-acq-dwell-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto rig = surrogate();
  daemon::RunStore store(dir);
  std::mutex m;
  std::vector<daemon::json> frames;
  {
    SweepEngine engine(*rig, store, "test", [](const std::string&, const daemon::json&) {}, o);
    engine.acquisition().set_publisher([&](acq::LiveFrame&& fr) {
      if (fr.method != "live.point") return;
      std::lock_guard lock(m);
      frames.push_back(fr.params["point"]);
    });
    daemon::SweepPlan plan;
    plan.amplitude_m = 0.026e-3;
    plan.frequencies_hz = std::move(f);
    plan.settle_s = settle_s;
    plan.dwell_s = dwell_s;
    EXPECT_TRUE(engine.start(plan, {"t", "in-process"}));
    engine.join();
    if (status) *status = engine.status();
    for (int i = 0; i < 100; ++i) {  // the last frame may still be with the publisher
      {
        std::lock_guard lock(m);
        if (frames.size() == plan.frequencies_hz.size()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    engine.acquisition().set_publisher({});
  }
  std::filesystem::remove_all(dir);
  return frames;
}

}  // namespace

TEST(Settling, TheStationarityTestStartsAcquisitionBeforeTheMaximumWait) {
  acq::LoopOptions o;
  const auto pts = sweep_points(o, {60, 150, 250}, 3.0, 1.0);
  ASSERT_EQ(pts.size(), 3u);
  for (const auto& p : pts) {
    const double settle = p["acquisition"]["settle_s"].get<double>();
    EXPECT_GE(settle, 0.6 - 1e-9) << "six 0.1 s blocks are needed first";
    EXPECT_LT(settle, 3.0) << p.dump();
  }
}

TEST(Settling, AFixedSettleWaitsItsTimeAndTheMaximumBoundsTheTest) {
  acq::LoopOptions fixed;
  fixed.settle.stationary_test = false;
  for (const auto& p : sweep_points(fixed, {150}, 1.3, 1.0)) {
    EXPECT_NEAR(p["acquisition"]["settle_s"].get<double>(), 1.3, 1e-6);
  }
  acq::LoopOptions strict;  // a test that cannot pass: the maximum wait ends the settling
  strict.settle.z = 0.0;
  strict.settle.rel_tol = 0.0;
  strict.settle.abs_tol_rad_s = 0.0;
  for (const auto& p : sweep_points(strict, {150}, 1.2, 1.0)) {
    EXPECT_NEAR(p["acquisition"]["settle_s"].get<double>(), 1.2, 1e-6);
  }
}

TEST(EarlyEnd, TheDwellEndsOnceOmegasErrorIsBelowTheTarget) {
  acq::LoopOptions o;
  o.settle.target_stderr_rad_s = 0.02;  // loose: reached well before the 4 s dwell
  o.settle.min_dwell_s = 0.5;
  // The blocking error of a few-second record at 200 Hz rarely converges on this scene; the
  // mechanism is what is tested here (the default also waits for convergence).
  o.settle.early_end_needs_converged = false;
  daemon::json st;
  const auto pts = sweep_points(o, {150, 250}, 1.0, 4.0, &st);
  ASSERT_EQ(pts.size(), 2u);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double dwell = pts[i]["acquisition"]["dwell_s"].get<double>();
    EXPECT_GE(dwell, 0.5 - 1e-9);
    EXPECT_LT(dwell, 4.0) << pts[i].dump();
    const daemon::json& p = st["run"]["points"][i];
    EXPECT_EQ(p["status"], "ok");
    EXPECT_LT(p["omega_err_rad_s"].get<double>(), 0.02);
    EXPECT_NEAR(p["theta_samples"].get<double>(), dwell * 200.0, 1.0) << "the stored window is the shortened one";
  }
  acq::LoopOptions off;  // the default: the whole dwell
  for (const auto& p : sweep_points(off, {150}, 1.0, 2.0)) EXPECT_NEAR(p["acquisition"]["dwell_s"].get<double>(), 2.0, 1e-6);
}
