// Lost encoder frames are counted, not hidden: the PDO gap counter on synthetic arrival times
// (jitter and late bursts are not losses; frames that never came are, once each), and through
// the loop and the sweep, per stream, per point and in the run file. Pacing: a scene with
// pace = 1 runs in real time from the first sweep, however long the clock sat idle.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "harness.hpp"
#include "rheovane/daemon/h5.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/drivers/pdo_gaps.hpp"

using namespace acqtest;
using Wall = std::chrono::steady_clock;

namespace {

constexpr double period = 0.002;  // the encoder's default event timer, 500 Hz

// Feeds arrival times to a counter; returns the total it reported.
std::uint64_t count_lost(const std::vector<double>& arrivals) {
  drivers::PdoGapCounter gaps(period);
  std::uint64_t lost = 0;
  for (double t : arrivals) lost += gaps.on_frame(t);
  return lost;
}

// Passes the inner angle stream on but withholds every `every`-th sample, marking the next one
// with what was withheld (as the CAN driver reports a gap in the TPDO grid).
class LossyAngle final : public hal::AngleSensor {
 public:
  LossyAngle(hal::AngleSensor& inner, int every) : inner_(inner), every_(every) {}
  std::string name() const override { return "lossy " + inner_.name(); }
  std::string endpoint() const override { return inner_.endpoint(); }
  hal::Outcome init() override { return inner_.init(); }
  hal::Outcome safe_off() override { return inner_.safe_off(); }
  double nominal_rate_hz() const override { return inner_.nominal_rate_hz(); }
  double resolution_rad() const override { return inner_.resolution_rad(); }
  hal::ReadResult read(std::span<hal::Sample> out) override {
    hal::ReadResult r = inner_.read(out);
    std::uint32_t kept = 0;
    for (std::uint32_t i = 0; i < r.count; ++i) {
      if (++seen_ % every_ == 0) {
        ++pending_;
        ++withheld_;
        continue;
      }
      out[kept] = out[i];
      out[kept].lost_before += pending_;
      pending_ = 0;
      ++kept;
    }
    r.count = kept;
    return r;
  }
  std::uint64_t withheld() const { return withheld_; }

 private:
  hal::AngleSensor& inner_;
  int every_;
  std::uint64_t seen_ = 0, withheld_ = 0;
  std::uint32_t pending_ = 0;
};

class LossyRig final : public hal::Rig {
 public:
  LossyRig(std::unique_ptr<hal::Rig> inner, int every) : inner_(std::move(inner)), angle_(inner_->angle(), every) {}
  std::string description() const override { return "lossy " + inner_->description(); }
  hal::Clock& clock() override { return inner_->clock(); }
  hal::ShakerDrive& shaker() override { return inner_->shaker(); }
  hal::MotorSupply& motor() override { return inner_->motor(); }
  hal::AngleSensor& angle() override { return angle_; }
  hal::DisplacementSensor& displacement() override { return inner_->displacement(); }
  const LossyAngle& lossy() const { return angle_; }

 private:
  std::unique_ptr<hal::Rig> inner_;
  LossyAngle angle_;
};

}  // namespace

TEST(PdoGapCounter, JitterIsNotALossButAFrameThatNeverCameIsCountedOnce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3 * period, 0.3 * period);
  std::vector<double> arrivals;
  const std::vector<int> missing = {100, 101, 350, 700, 1200};
  for (int k = 0; k < 1500; ++k) {
    if (std::find(missing.begin(), missing.end(), k) == missing.end()) arrivals.push_back(k * period + jitter(rng));
  }
  EXPECT_EQ(count_lost(arrivals), missing.size());
}

TEST(PdoGapCounter, ALateBurstThatCatchesUpLosesNothing) {
  std::vector<double> arrivals;
  for (int k = 0; k < 1000; ++k) {
    // Frames 300..309 are held by a loaded host and delivered together at frame 310's time.
    arrivals.push_back(k >= 300 && k < 310 ? 310 * period + (k - 300) * 1e-6 : k * period);
  }
  EXPECT_EQ(count_lost(arrivals), 0u);
}

TEST(PdoGapCounter, ASilenceIsCountedInPeriodsAndTheGridFollowsADriftingSender) {
  std::vector<double> arrivals;
  for (int k = 0; k < 5000; ++k) {
    if (k >= 2000 && k < 2050) continue;   // 50 frames that never came
    arrivals.push_back(k * period * 1.0001);  // a sender 100 ppm slow: 0.5 periods over 5000 frames
  }
  EXPECT_EQ(count_lost(arrivals), 50u);
}

TEST(LostFrames, AreCountedPerStreamPerPointAndInTheRunFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-acq-lost-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  LossyRig rig(surrogate(), 50);  // 2 % of theta lost
  daemon::RunStore store(dir);
  daemon::json status;
  {
    daemon::SweepEngine engine(rig, store, "lost", [](const std::string&, const daemon::json&) {});
    daemon::SweepPlan plan;
    plan.frequencies_hz = {60, 150};
    plan.settle_s = 0.5;
    plan.dwell_s = 1.0;
    ASSERT_TRUE(engine.start(plan, {"t", "in-process"}));
    engine.join();
    status = engine.status();
    const auto& c = engine.acquisition().counters(acq::StreamId::theta);
    EXPECT_GT(c.lost.load(), 0u);
    EXPECT_LE(c.lost.load(), rig.lossy().withheld());  // the last withheld ones are still pending
    EXPECT_GE(c.lost.load() + 1, rig.lossy().withheld());
    EXPECT_EQ(engine.acquisition().monitor().streams[0].lost, c.lost.load());
    EXPECT_EQ(engine.acquisition().counters(acq::StreamId::dz).lost.load(), 0u);
  }
  ASSERT_EQ(status["run"]["state"], "complete") << status.dump();
  daemon::h5::Handle f = daemon::h5::open_file_readonly(status["run"]["file"].get<std::string>());
  daemon::h5::Handle points = daemon::h5::open_group(f.id(), "entry/points");
  const auto names = daemon::h5::child_names(points.id());
  ASSERT_EQ(names.size(), 2u);
  for (std::size_t i = 0; i < names.size(); ++i) {
    const daemon::json& p = status["run"]["points"][i];
    const auto taken = p["theta_samples"].get<std::size_t>(), lost = p["lost_theta"].get<std::size_t>();
    // One sample in 50 withheld: the window (1 s at 200 Hz) holds 196 and misses 4 (+-1 at its edges).
    EXPECT_NEAR(static_cast<double>(lost), 4.0, 1.0) << p.dump();
    EXPECT_NEAR(static_cast<double>(taken + lost), 200.0, 1.0) << p.dump();
    EXPECT_EQ(p["lost_dz"], 0) << p.dump();
    daemon::h5::Handle g = daemon::h5::open_group(points.id(), names[i]);
    EXPECT_EQ(daemon::h5::read_attr_double(g.id(), "lost_theta").value_or(-1.0), static_cast<double>(lost));
  }
  std::filesystem::remove_all(dir);
}

TEST(Pacing, APacedClockRunsInRealTimeAfterSittingIdle) {
  auto rig = surrogate("pace = 1\n");
  hal::Clock& clock = rig->clock();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // the daemon sat idle
  const auto t0 = Wall::now();
  for (double t = 0.05; t <= 0.4 + 1e-9; t += 0.05) clock.wait_until(t);
  const double wall = std::chrono::duration<double>(Wall::now() - t0).count();
  EXPECT_GE(wall, 0.35) << "0.4 s of rig time must take about 0.4 s, not catch up on the idle time";
  EXPECT_LT(wall, 1.5);
}
