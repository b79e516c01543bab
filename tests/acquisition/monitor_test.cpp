// The live monitor (AcquisitionLoop::monitor()): its rolling estimates on synthetic signals,
// and on the surrogate rig the drive line's amplitude and acceleration at the point's frequency,
// the rolling omega, and the newest stamps and counts per stream.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <numbers>
#include <thread>

#include "harness.hpp"
#include "rheovane/daemon/acq_rolling.hpp"
#include "rheovane/daemon/interlocks.hpp"

using namespace acqtest;

namespace {

constexpr double two_pi = 2.0 * std::numbers::pi;

}  // namespace

TEST(RollingLockIn, FindsTheLineAmplitudeOverAnOffsetAndOtherLines) {
  acq::RollingLockIn lockin;
  EXPECT_FALSE(lockin.amplitude()) << "no complete block yet";
  lockin.reset(50.0, 0.0);
  const double a = 26e-6;
  for (int i = 0; i < 450; ++i) {  // 0.3 s at 1500 Hz
    const double t = i / 1500.0;
    lockin.add(t, 1e-3 + a * std::sin(two_pi * 50 * t + 0.3) + 0.2 * a * std::sin(two_pi * 100 * t));
  }
  ASSERT_TRUE(lockin.amplitude());
  EXPECT_NEAR(*lockin.amplitude(), a, 0.02 * a);
}

TEST(RollingLockIn, ForgetsWhatIsOlderThanItsSpan) {
  acq::RollingLockIn lockin;
  lockin.reset(50.0, 0.0);
  double t = 0.0;
  for (; t < 0.5; t += 1 / 1500.0) lockin.add(t, 1e-4 * std::sin(two_pi * 50 * t));
  for (; t < 0.8; t += 1 / 1500.0) lockin.add(t, 1e-5 * std::sin(two_pi * 50 * t));  // the drive drops
  ASSERT_TRUE(lockin.amplitude());
  EXPECT_NEAR(*lockin.amplitude(), 1e-5, 0.05e-5) << "the old amplitude must have left the 0.2 s window";
}

TEST(RollingSlope, GivesTheRateOfARampAndNothingFromTooFewSamples) {
  acq::RollingSlope slope;
  slope.add(0.0, 5.0);
  EXPECT_FALSE(slope.slope());
  for (int i = 1; i < 100; ++i) slope.add(i / 200.0, 5.0 + 3.5 * i / 200.0 + ((i % 2) ? 1e-3 : -1e-3));
  ASSERT_TRUE(slope.slope());
  EXPECT_NEAR(*slope.slope(), 3.5, 0.01);
}

TEST(LiveMonitor, ReportsTheDriveLineOmegaAndStreamStampsOfTheSurrogateRig) {
  auto rig = surrogate();
  acq::LoopOptions o;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), rig->displacement(), o);
  const acq::LiveMonitor before = loop.monitor();
  for (const auto& s : before.streams) {
    EXPECT_FALSE(s.newest_sample_s);
    EXPECT_FALSE(s.newest_valid_s);
    EXPECT_EQ(s.taken, 0u);
  }
  EXPECT_FALSE(before.drive_amplitude_m);
  EXPECT_FALSE(before.omega_rad_s);
  EXPECT_FALSE(before.estimates_at_s);

  loop.start();
  // Read the monitor from another thread throughout, as the supervisor does.
  std::atomic<bool> reading{true};
  std::atomic<int> reads{0};
  std::thread reader([&] {
    while (reading) {
      (void)loop.monitor();
      ++reads;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  const double f = 60.0, amplitude = 0.026e-3;
  const auto points = mini_sweep(*rig, loop, {f}, 1.0, 1.0);
  ASSERT_EQ(points.size(), 1u);
  // The readers drain the last chunk on their own time: wait (bounded) until they have.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  auto drained = [&](const acq::LiveMonitor& x) {
    for (const auto& s : x.streams) {
      if (!s.newest_sample_s || *s.newest_sample_s < x.updated_at_s - 0.01) return false;
    }
    return true;
  };
  acq::LiveMonitor m = loop.monitor();
  while (!drained(m) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    m = loop.monitor();
  }
  reading = false;
  reader.join();
  EXPECT_GT(reads.load(), 0);

  ASSERT_TRUE(m.drive_frequency_hz);
  EXPECT_EQ(*m.drive_frequency_hz, f);
  ASSERT_TRUE(m.drive_amplitude_m && m.plate_acceleration_m_s2);
  // The last 0.2 s taken include the point's end, when safe_off had not yet been called: the
  // drive line is the scene's amplitude.
  EXPECT_NEAR(*m.drive_amplitude_m, amplitude, 0.1 * amplitude);
  EXPECT_NEAR(*m.plate_acceleration_m_s2, std::pow(two_pi * f, 2) * *m.drive_amplitude_m, 1e-12);
  ASSERT_TRUE(m.estimates_at_s);
  EXPECT_LE(*m.estimates_at_s, m.updated_at_s);
  EXPECT_GT(*m.estimates_at_s, m.updated_at_s - 0.2) << "the estimates follow the newest samples";
  ASSERT_TRUE(m.omega_rad_s);
  ASSERT_TRUE(points[0].omega.ok);
  EXPECT_NEAR(*m.omega_rad_s, points[0].omega.omega_rad_s, 0.3 * std::abs(points[0].omega.omega_rad_s) + 0.05);
  for (std::size_t s = 0; s < acq::stream_count; ++s) {
    const acq::StreamMonitor& sm = m.streams[s];
    ASSERT_TRUE(sm.newest_sample_s && sm.newest_valid_s) << acq::stream_names[s];
    EXPECT_LE(*sm.newest_sample_s, m.updated_at_s);
    EXPECT_GE(*sm.newest_sample_s, m.updated_at_s - 0.01) << "the newest sample is recent";
    EXPECT_EQ(sm.taken, loop.counters(static_cast<acq::StreamId>(s)).read.load());
    EXPECT_EQ(sm.lost, 0u);
    EXPECT_EQ(sm.read_errors, 0u);
  }
  loop.stop();
}

// CI found it: at pace = 0 the clock ran 1.5 s ahead while the laser's reader had not been
// scheduled yet, and the supervisor judged the laser silent against the encoder's stamps. The
// monitor's drain marks let a lagging reader be told from a silent sensor.
TEST(LiveMonitor, AReaderTheHostDoesNotScheduleDoesNotMakeItsSensorLookSilent) {
  auto rig = surrogate();
  Gated<hal::DisplacementSensor> dz(rig->displacement());
  acq::LoopOptions o;
  acq::AcquisitionLoop loop(rig->clock(), rig->angle(), dz, o);
  dz.set_open(false);
  loop.start();
  daemon::InterlockInputs in;
  in.point_active = true;
  in.active_since_s = 0.0;
  auto dz_check = [&] {
    in.live = loop.monitor();
    return daemon::evaluate_interlocks(in, {}).at(static_cast<std::size_t>(daemon::InterlockId::dz_silent));
  };
  auto wait_for = [&](auto done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!done(loop.monitor()) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return done(loop.monitor());
  };
  rig->clock().wait_until(1.5);
  ASSERT_TRUE(wait_for([](const acq::LiveMonitor& m) { return m.streams[0].newest_sample_s.value_or(0.0) > 1.49; }));
  const daemon::InterlockCheck lagging = dz_check();
  EXPECT_FALSE(lagging.tripped) << lagging.detail;
  dz.set_open(true);
  ASSERT_TRUE(wait_for([](const acq::LiveMonitor& m) { return m.streams[1].drained_to_s.value_or(0.0) >= 1.5; }));
  const daemon::InterlockCheck caught_up = dz_check();
  EXPECT_TRUE(caught_up.judged);
  EXPECT_FALSE(caught_up.tripped) << caught_up.detail;
  EXPECT_LT(caught_up.value.value_or(1.0), 0.01) << "the laser delivered up to its reader's drain mark";
  loop.stop();
}
