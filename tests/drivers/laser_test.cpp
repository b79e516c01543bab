// OptoNcdtLaser conformance (against the virtual ILD1402 on a pseudo-terminal, or a real sensor
// with RHEOVANE_LASER_DEVICE=/dev/ttyUSB0) and fault tests: error codes flagged, lost bytes
// resynchronised, a silent sensor reported and recovered.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "fake_rig.hpp"
#include "rheovane/drivers/optoncdt_laser.hpp"
#include "rheovane/drivers/serial_stream.hpp"
#include "rheovane/sim/instruments/rig_host.hpp"
#include "rheovane/sim/instruments/virtual_laser.hpp"
#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using namespace std::chrono_literals;

namespace {

struct LaserBench {
  rheovane::testing::FakeRig* rig = nullptr;
  std::unique_ptr<sim::instruments::RigHost> host;
  std::unique_ptr<sim::instruments::VirtualLaser> laser;
  hal::MonotonicClock clock;
  std::unique_ptr<drivers::OptoNcdtLaser> driver;
  bool real = false;

  explicit LaserBench(sim::instruments::VirtualLaserConfig vc = {}) {
    auto real_dev = rheovane::testing::real_target("RHEOVANE_LASER_DEVICE");
    std::string path;
    if (real_dev) {
      real = true;
      path = *real_dev;
    } else {
      auto r = std::make_unique<rheovane::testing::FakeRig>(5000.0);
      rig = r.get();
      host = std::make_unique<sim::instruments::RigHost>(std::move(r), 0.001);
      host->start();
      laser = std::make_unique<sim::instruments::VirtualLaser>(host.get(), vc);
      laser->start();
      path = laser->device_path();
    }
    drivers::OptoNcdtConfig c;
    c.stall_timeout = 300ms;  // generous: 2 cores shared by several builds can starve a thread that long
    c.backoff_initial = 20ms;
    c.backoff_max = 100ms;
    if (const char* mr = std::getenv("RHEOVANE_LASER_MR_MM")) c.measuring_range_mm = std::atof(mr);
    driver = std::make_unique<drivers::OptoNcdtLaser>(c, std::make_unique<drivers::SerialStream>(path, 115200), clock);
  }
  ~LaserBench() {
    driver.reset();
    if (laser) laser->stop();
    if (host) host->stop();
  }
  // Collects until n samples have come (or max_d passed): robust to a loaded machine.
  std::vector<hal::Sample> collect_at_least(std::size_t n, std::chrono::milliseconds max_d) {
    std::vector<hal::Sample> all;
    auto end = std::chrono::steady_clock::now() + max_d;
    while (all.size() < n && std::chrono::steady_clock::now() < end) {
      auto more = collect(20ms);
      all.insert(all.end(), more.begin(), more.end());
    }
    return all;
  }
  std::vector<hal::Sample> collect(std::chrono::milliseconds d, hal::Status* worst = nullptr) {
    std::vector<hal::Sample> all;
    std::array<hal::Sample, 512> buf{};
    auto end = std::chrono::steady_clock::now() + d;
    while (std::chrono::steady_clock::now() < end) {
      auto r = driver->read(buf);
      if (worst && r.status_code != 0) *worst = static_cast<hal::Status>(r.status_code);
      all.insert(all.end(), buf.begin(), buf.begin() + r.count);
      std::this_thread::sleep_for(5ms);
    }
    return all;
  }
};

TEST(LaserConformance, StartsStreamingAtTheScanRateWithMonotonicStamps) {
  LaserBench b;
  auto o = b.driver->init();
  ASSERT_TRUE(o.ok()) << o.message;
  b.collect(50ms);  // settle
  auto s = b.collect(400ms);
  ASSERT_FALSE(s.empty());
  double span = s.back().t_s - s.front().t_s;
  double rate = (static_cast<double>(s.size()) - 1) / span;
  EXPECT_NEAR(rate, 1500.0, 150.0) << s.size() << " samples in " << span << " s; sent "
                                   << (b.laser ? b.laser->status().values_sent : 0) << ", decoded "
                                   << b.driver->stats().values << ", resyncs " << b.driver->stats().resyncs;
  for (std::size_t i = 1; i < s.size(); ++i) ASSERT_GT(s[i].t_s, s[i - 1].t_s);
  EXPECT_TRUE(b.driver->safe_off().ok()) << b.driver->last_error();
}

TEST(LaserConformance, PlateAtRestReadsZeroWithinOneStep) {
  LaserBench b;
  if (b.real) GTEST_SKIP() << "needs the virtual rig's known plate position";
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  auto s = b.collect_at_least(200, 3s);
  ASSERT_GE(s.size(), 200u) << b.driver->last_error();
  for (std::size_t i = 0; i < s.size(); ++i) {
    ASSERT_TRUE(s[i].valid) << "sample " << i << " of " << s.size() << ": " << b.driver->last_error();
    ASSERT_NEAR(s[i].value, 0.0, b.driver->resolution_m());
  }
  auto st = b.laser->status();
  EXPECT_TRUE(st.rs422);
  EXPECT_FALSE(st.ascii);
  EXPECT_EQ(st.reboots, 0);  // the rate already matched: no SET_SCANRATE, which reboots the sensor
}

TEST(LaserConformance, FollowsTheVibratingPlate) {
  LaserBench b;
  if (b.real) GTEST_SKIP() << "needs the virtual rig's shaker";
  b.host->with_rig([](hal::Rig& r) { return r.shaker().set_sine(20.0, 1.0e-3); });  // 1 mm at 20 Hz
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  auto s = b.collect_at_least(450, 3s);  // 0.3 s at 1500 Hz: six periods of 20 Hz
  ASSERT_GE(s.size(), 450u) << b.driver->last_error();
  double lo = 1, hi = -1;
  for (const auto& x : s) {
    ASSERT_TRUE(x.valid) << b.driver->last_error();
    lo = std::min(lo, x.value);
    hi = std::max(hi, x.value);
  }
  // 1500 Hz sampling of a 20 Hz sine: the extremes are within 0.02 % of the amplitude; the
  // margin covers the rig host's interpolation when the machine is loaded.
  EXPECT_NEAR(hi, 1.0e-3, 0.03e-3) << s.size() << " samples";
  EXPECT_NEAR(lo, -1.0e-3, 0.03e-3) << s.size() << " samples";
}

TEST(LaserFaults, ErrorCodesBecomeFlaggedSamplesNeverDropped) {
  LaserBench b;
  if (b.real) GTEST_SKIP();
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  sim::instruments::LinkFaults f;
  f.sensor_error_code = 16374;
  f.sensor_error_every = 10;
  b.laser->set_faults(f);
  b.collect(50ms);
  // Every 10th value sent carries the code, so in a window where nothing went missing,
  // consecutive flagged samples are exactly 10 apart: every code flagged, none dropped, none
  // invented. A loaded machine can stall the pty (each stall adds a flagged sample of its own)
  // or starve the virtual sensor, which then loses values before they reach the driver (seen at
  // load 11 on 2 cores: gaps of 13 or 16 with no stall, resync or ring loss counted): such a
  // window is taken again, up to 8 times, and one of them must be exact. A driver that dropped,
  // invented or misplaced samples by itself would never give an exact window.
  int tries = 0;
  bool clean = false;
  std::size_t total = 0, codes = 0;
  std::ostringstream seen;
  for (; tries < 8 && !clean; ++tries) {
    const auto before = b.driver->stats();
    const auto s = b.collect_at_least(450, 3s);
    const auto after = b.driver->stats();
    ASSERT_GE(s.size(), 450u) << b.driver->last_error();
    const bool link_trouble = after.stalls != before.stalls || after.restarts != before.restarts ||
                              after.resyncs != before.resyncs || after.lost != before.lost;
    std::vector<std::size_t> flagged;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (!s[i].valid) {
        ASSERT_TRUE(std::isnan(s[i].value)) << "sample " << i;
        flagged.push_back(i);
      }
    ASSERT_GE(flagged.size(), 2u) << "of " << s.size();
    clean = !link_trouble && flagged.front() < 10;
    for (std::size_t k = 1; k < flagged.size(); ++k) {
      const std::size_t gap = flagged[k] - flagged[k - 1];
      clean = clean && gap == 10;
    }
    total = s.size();
    codes = flagged.size();
    seen << " [" << flagged.size() << " of " << s.size() << (link_trouble ? ", link trouble" : "") << "]";
  }
  EXPECT_TRUE(clean) << "no window of 8 had every 10th sample flagged and nothing else:" << seen.str();
  EXPECT_NEAR(static_cast<double>(codes), static_cast<double>(total) / 10.0, 1.0);
  EXPECT_NE(b.driver->last_error().find("object too far"), std::string::npos) << b.driver->last_error();
}

TEST(LaserFaults, LostAndCorruptedBytesAreResynchronised) {
  // Isolated faults (never two adjacent bytes): each costs one value, never a wrong value.
  // (Two adjacent faults can pair the wrong bytes; the 2-byte format cannot detect that.)
  LaserBench b;
  if (b.real) GTEST_SKIP();
  b.host->with_rig([](hal::Rig& r) { return r.shaker().set_sine(20.0, 1.0e-3); });
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  for (int phase = 0; phase < 2; ++phase) {
    sim::instruments::LinkFaults f;
    (phase == 0 ? f.drop_every : f.garble_every) = 97;  // odd: hits H and L bytes in turn
    b.laser->set_faults(f);
    b.collect(20ms);
    auto before = b.driver->stats().resyncs;
    auto s = b.collect_at_least(400, 3s);
    ASSERT_GE(s.size(), 400u) << b.driver->last_error();
    // Only values beyond the amplitude are caught here: a step check between neighbours (a 1 mm,
    // 20 Hz sine moves at most 0.084 mm per 1500 Hz sample) was tried and fails on a loaded
    // machine, where the virtual laser itself skips model time between values it sends.
    int wild = 0;
    for (const auto& x : s) wild += !x.valid || std::fabs(x.value) > 1.0e-3 + 2 * b.driver->resolution_m();
    EXPECT_EQ(wild, 0) << "phase " << phase << ": of " << s.size();
    EXPECT_GT(b.driver->stats().resyncs, before) << "phase " << phase;
  }
}

TEST(LaserFaults, SilentSensorIsReportedWithinTheStallTimeoutAndRecovers) {
  LaserBench b;
  if (b.real) GTEST_SKIP();
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  sim::instruments::LinkFaults f;
  f.refuse_connections = true;  // unplugged: nothing in, nothing out
  b.laser->set_faults(f);
  hal::Status worst = hal::Status::ok;
  auto s = b.collect(600ms, &worst);  // stall timeout 300 ms
  EXPECT_EQ(worst, hal::Status::timeout);
  EXPECT_TRUE(std::any_of(s.begin(), s.end(), [](const hal::Sample& x) { return !x.valid; }));
  EXPECT_NE(b.driver->last_error().find("laser (optoNCDT ILD1402) at serial://"), std::string::npos)
      << b.driver->last_error();
  b.laser->set_faults({});
  auto deadline = std::chrono::steady_clock::now() + 3s;
  while (b.driver->stats().restarts == 0 && std::chrono::steady_clock::now() < deadline) b.collect(20ms);
  EXPECT_GE(b.driver->stats().restarts, 1u) << b.driver->last_error();
  auto after = b.collect_at_least(100, 3s);
  EXPECT_GT(std::count_if(after.begin(), after.end(), [](const hal::Sample& x) { return x.valid; }), 50)
      << b.driver->last_error();
}

TEST(LaserFaults, WrongMeasuringRangeIsRefusedAtInit) {
  rheovane::testing::FakeRig rig;
  sim::instruments::VirtualLaserConfig vc;
  vc.measuring_range_mm = 50.0;
  vc.model = "ILD1402-50";
  sim::instruments::VirtualLaser laser(nullptr, vc);
  laser.start();
  hal::MonotonicClock clock;
  drivers::OptoNcdtConfig c;  // says 10 mm
  drivers::OptoNcdtLaser d(c, std::make_unique<drivers::SerialStream>(laser.device_path(), 115200), clock);
  auto o = d.init();
  EXPECT_FALSE(o.ok());
  EXPECT_NE(o.message.find("GET_INFO"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("fix measuring_range_mm"), std::string::npos) << o.message;
  laser.stop();
}

TEST(LaserFaults, NoSensorTimesOutNamingTheCommand) {
  sim::instruments::VirtualLaser laser(nullptr);  // never started: a dead sensor on a live port
  hal::MonotonicClock clock;
  drivers::OptoNcdtConfig c;
  c.command_timeout = 100ms;
  drivers::OptoNcdtLaser d(c, std::make_unique<drivers::SerialStream>(laser.device_path(), 115200), clock);
  auto t0 = std::chrono::steady_clock::now();
  auto o = d.init();
  EXPECT_FALSE(o.ok());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  EXPECT_NE(o.message.find("---R"), std::string::npos) << o.message;  // the first thing sent
  EXPECT_NE(o.message.find("no reply within 100 ms"), std::string::npos) << o.message;
}

// --- the sensor's boot and protocol (issue 17, items 2 and 5) ------------------------------

TEST(LaserBoot, AnotherRateIsSetOnceAndTheWholeBootTextAwaited) {
  sim::instruments::VirtualLaserConfig vc;
  vc.scan_rate_hz = 1000.0;  // saved in the sensor; the config asks 1500
  vc.boot_line_s = 0.02;     // 7 lines over 140 ms, "CI1402" on the third: commands are lost until the end
  LaserBench b(vc);
  auto o = b.driver->init();
  ASSERT_TRUE(o.ok()) << o.message;
  EXPECT_EQ(b.laser->status().reboots, 1);
  EXPECT_DOUBLE_EQ(b.laser->status().scan_rate_hz, 1500.0);
  auto s = b.collect_at_least(300, 3s);
  ASSERT_GE(s.size(), 300u) << b.driver->last_error();
  const double rate = (static_cast<double>(s.size()) - 1) / (s.back().t_s - s.front().t_s);
  EXPECT_NEAR(rate, 1500.0, 150.0);
  for (const auto& x : s) ASSERT_TRUE(x.valid) << b.driver->last_error();
}

TEST(LaserBoot, ARestartAfterALostLineDoesNotRebootTheSensor) {
  sim::instruments::VirtualLaserConfig vc;
  vc.scan_rate_hz = 750.0;
  LaserBench b(vc);
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  ASSERT_EQ(b.laser->status().reboots, 1);
  sim::instruments::LinkFaults f;
  f.refuse_connections = true;  // unplugged for a while: the driver restarts the start-up sequence
  b.laser->set_faults(f);
  b.collect(450ms);
  b.laser->set_faults({});
  auto deadline = std::chrono::steady_clock::now() + 3s;
  while (b.driver->stats().restarts == 0 && std::chrono::steady_clock::now() < deadline) b.collect(20ms);
  ASSERT_GE(b.driver->stats().restarts, 1u) << b.driver->last_error();
  EXPECT_EQ(b.laser->status().reboots, 1) << "a restart re-sent SET_SCANRATE";
  auto after = b.collect_at_least(100, 3s);
  EXPECT_GE(after.size(), 100u) << b.driver->last_error();
}

TEST(LaserProtocol, ASensorInTheIld1401ProtocolIsRefusedSayingHowToSwitch) {
  sim::instruments::VirtualLaserConfig vc;
  vc.ild1401_protocol = true;  // streams 12-bit words, answers ---R only
  sim::instruments::VirtualLaser laser(nullptr, vc);
  laser.start();
  hal::MonotonicClock clock;
  drivers::OptoNcdtConfig c;
  drivers::OptoNcdtLaser d(c, std::make_unique<drivers::SerialStream>(laser.device_path(), 115200), clock);
  auto o = d.init();
  EXPECT_EQ(o.status, hal::Status::error) << o.message;
  EXPECT_NE(o.message.find("answers ---14CI1"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("ILD1401 data protocol"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("SET_CIMODE_1402"), std::string::npos) << o.message;
  laser.stop();
}

}  // namespace
