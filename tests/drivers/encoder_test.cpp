// CanEncoder conformance against the virtual CiA 406 node on the CAN datagram stand-in (or a
// real bus with RHEOVANE_ENCODER_BUS=can://can0 and RHEOVANE_ENCODER_NODE=n), and fault tests:
// lost heartbeat, node reset, SDO aborts. SocketCAN itself is exercised where vcan exists.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "fake_rig.hpp"
#include "rheovane/drivers/can_encoder.hpp"
#include "rheovane/sim/instruments/rig_host.hpp"
#include "rheovane/sim/instruments/virtual_encoder.hpp"
#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using namespace std::chrono_literals;
namespace co = rheovane::protocols::canopen;

namespace {

struct EncoderBench {
  rheovane::testing::FakeRig* rig = nullptr;
  std::unique_ptr<sim::instruments::RigHost> host;
  std::unique_ptr<sim::instruments::VirtualEncoder> node;
  hal::MonotonicClock clock;
  std::unique_ptr<drivers::CanEncoder> driver;
  bool real = false;

  explicit EncoderBench(sim::instruments::VirtualEncoderConfig vc = {}) {
    auto bus = rheovane::testing::real_target("RHEOVANE_ENCODER_BUS");
    drivers::CanEncoderConfig c;
    c.heartbeat_ms = 20;
    c.backoff_initial = 20ms;
    c.backoff_max = 100ms;
    std::string address;
    if (bus) {
      real = true;
      address = *bus;
      if (const char* n = std::getenv("RHEOVANE_ENCODER_NODE")) c.node = static_cast<std::uint8_t>(std::atoi(n));
    } else {
      auto r = std::make_unique<rheovane::testing::FakeRig>(2000.0);
      rig = r.get();
      host = std::make_unique<sim::instruments::RigHost>(std::move(r), 0.001);
      host->start();
      node = std::make_unique<sim::instruments::VirtualEncoder>(host.get(), vc);
      node->start();
      address = node->address();
    }
    driver = std::make_unique<drivers::CanEncoder>(c, drivers::make_can_transport(address), clock);
  }
  ~EncoderBench() {
    driver.reset();
    if (node) node->stop();
    if (host) host->stop();
  }
  std::vector<hal::Sample> collect(std::chrono::milliseconds d, hal::Status* worst = nullptr) {
    std::vector<hal::Sample> all;
    std::array<hal::Sample, 256> buf{};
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

TEST(EncoderConformance, SetupLeavesTheNodeOperationalStreamingAtTheEventTimer) {
  EncoderBench b;
  auto o = b.driver->init();
  ASSERT_TRUE(o.ok()) << o.message;
  EXPECT_GT(b.driver->units_per_revolution(), 0u);
  if (b.node) {
    EXPECT_EQ(b.node->state(), co::NmtState::operational);
  }
  auto s = b.collect(300ms);
  ASSERT_GT(s.size(), 50u);
  double rate = (static_cast<double>(s.size()) - 1) / (s.back().t_s - s.front().t_s);
  EXPECT_NEAR(rate, 500.0, 100.0);  // 2 ms event timer
  for (const auto& x : s) ASSERT_TRUE(x.valid);
  EXPECT_GT(b.driver->stats().heartbeats, 3u);
  EXPECT_TRUE(b.driver->safe_off().ok()) << b.driver->last_error();
  if (b.node) {
    auto deadline = std::chrono::steady_clock::now() + 500ms;  // the node handles NMT on its own thread
    while (b.node->state() != co::NmtState::pre_operational && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(2ms);
    EXPECT_EQ(b.node->state(), co::NmtState::pre_operational);
  }
}

TEST(EncoderConformance, AngleFollowsTheVaneInRadians) {
  EncoderBench b;
  if (b.real) GTEST_SKIP() << "needs the virtual rig's motor";
  b.host->with_rig([](hal::Rig& r) {
    (void)r.motor().set_voltage(3.0);  // FakeRig: 2 rad/s per volt -> 6 rad/s
    return r.motor().set_output(true);
  });
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  b.collect(50ms);
  auto s = b.collect(400ms);
  ASSERT_GT(s.size(), 100u);
  double omega = (s.back().value - s.front().value) / (s.back().t_s - s.front().t_s);
  EXPECT_NEAR(omega, 6.0, 0.6);
  EXPECT_DOUBLE_EQ(b.driver->resolution_rad(), 2 * std::numbers::pi / 8192);
}

TEST(EncoderConformance, ScalingOffUsesThePhysicalResolutionNot6001) {
  // As shipped: 0x6000 bit 2 clear, so the position counts 0x6501 = 8192 steps per turn while
  // 0x6001 still says 3600; dividing by 0x6001 would make the vane turn 2.3x too fast.
  EncoderBench b;
  if (b.real) GTEST_SKIP() << "needs the virtual rig's motor";
  b.host->with_rig([](hal::Rig& r) {
    (void)r.motor().set_voltage(2.0);  // 4 rad/s
    return r.motor().set_output(true);
  });
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  EXPECT_EQ(b.driver->units_per_revolution(), 8192u);
  EXPECT_NE(b.driver->scaling().find("scaling off"), std::string::npos) << b.driver->scaling();
  EXPECT_NE(b.driver->scaling().find("6001:00 = 3600 is not applied"), std::string::npos) << b.driver->scaling();
  auto s = b.collect(300ms);
  ASSERT_GT(s.size(), 50u);
  EXPECT_NEAR((s.back().value - s.front().value) / (s.back().t_s - s.front().t_s), 4.0, 0.4);
}

TEST(EncoderConformance, ScalingOnUses6001And6002) {
  sim::instruments::VirtualEncoderConfig vc;
  vc.scaling_on = true;
  vc.preset = 3600u * 4096u - 100u;  // near the end of the scaled range 0x6002: the wrap must be at 0x6002
  EncoderBench b(vc);
  b.host->with_rig([](hal::Rig& r) {
    (void)r.motor().set_voltage(5.0);  // 10 rad/s
    return r.motor().set_output(true);
  });
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  EXPECT_EQ(b.driver->units_per_revolution(), 3600u);
  EXPECT_NE(b.driver->scaling().find("scaling on"), std::string::npos) << b.driver->scaling();
  auto s = b.collect(300ms);
  ASSERT_GT(s.size(), 50u);
  double max_step = 0;
  for (std::size_t i = 1; i < s.size(); ++i) max_step = std::max(max_step, std::fabs(s[i].value - s[i - 1].value));
  EXPECT_LT(max_step, 0.5);
  EXPECT_NEAR((s.back().value - s.front().value) / (s.back().t_s - s.front().t_s), 10.0, 1.0);
}

TEST(EncoderConformance, PdoRateIsEnforcedOnAnEncoderTimedBy6200AndMeasured) {
  // The virtual node takes TPDO1's period from 0x6200 (shipped at 10 ms) and ignores 1800:05;
  // at rest a type-254 TPDO of this vendor would send only on a change: neither may stop the
  // configured 500 Hz.
  EncoderBench b;
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  EXPECT_NEAR(b.driver->measured_rate_hz(), 500.0, 150.0);
  auto s = b.collect(300ms);
  ASSERT_GT(s.size(), 100u);
  ASSERT_TRUE(b.driver->safe_off().ok());
  std::uint32_t type = 0, cyclic = 0;
  ASSERT_EQ(b.driver->sdo_read(co::object::tpdo1_communication, 2, type), hal::Status::ok) << b.driver->last_error();
  EXPECT_EQ(type, 255u);  // CiA 301: device-profile-specific (254 is manufacturer-specific)
  if (!b.real) {
    ASSERT_EQ(b.driver->sdo_read(co::object::cyclic_timer_ms, 0, cyclic), hal::Status::ok) << b.driver->last_error();
    EXPECT_EQ(cyclic, 2u);
  }
}

TEST(EncoderFaults, ARateFarFromTheConfiguredOneIsRefused) {
  sim::instruments::VirtualEncoderConfig vc;
  vc.fixed_period_ms = 10;  // firmware period: 100 Hz whatever is written
  EncoderBench b(vc);
  if (b.real) GTEST_SKIP();
  auto o = b.driver->init();
  EXPECT_FALSE(o.ok());
  EXPECT_NE(o.message.find("TPDO1 rate check"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("configured 500.0 Hz"), std::string::npos) << o.message;
  EXPECT_NEAR(b.driver->measured_rate_hz(), 100.0, 40.0);
}

TEST(EncoderFaults, SdoAbortNamingAnotherObjectIsReportedNotTimedOut) {
  sim::instruments::VirtualEncoderConfig vc;
  vc.aborts_name_other_object = true;  // aborts carry 0000:00
  EncoderBench b(vc);
  if (b.real) GTEST_SKIP();
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  ASSERT_TRUE(b.driver->safe_off().ok());
  std::uint32_t v = 0;
  auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(b.driver->sdo_read(0x2345, 0, v), hal::Status::error);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 90ms);  // the answer, not the 100 ms timeout
  EXPECT_NE(b.driver->last_error().find("does not exist"), std::string::npos) << b.driver->last_error();
  EXPECT_NE(b.driver->last_error().find("the abort names object 0000:00"), std::string::npos) << b.driver->last_error();
}

TEST(EncoderConformance, PositionWrapAroundGivesAContinuousAngle) {
  sim::instruments::VirtualEncoderConfig vc;
  vc.preset = (8192u * 4096u) - 200u;  // 200 counts before the end of the 2^25 range
  EncoderBench b(vc);
  b.host->with_rig([](hal::Rig& r) {
    (void)r.motor().set_voltage(5.0);  // 10 rad/s = 13000 counts/s: wraps within ~15 ms
    return r.motor().set_output(true);
  });
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  auto s = b.collect(250ms);
  ASSERT_GT(s.size(), 50u);
  double max_step = 0;
  for (std::size_t i = 1; i < s.size(); ++i) max_step = std::max(max_step, std::fabs(s[i].value - s[i - 1].value));
  EXPECT_LT(max_step, 0.5);  // a wrap mistaken for motion would jump by 4096 turns
  EXPECT_GT(s.back().value - s.front().value, 1.0);
}

TEST(EncoderFaults, LostHeartbeatFlagsSamplesAndRecovers) {
  EncoderBench b;
  if (b.real) GTEST_SKIP();
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  b.collect(50ms);
  sim::instruments::LinkFaults f;
  f.heartbeat_lost = true;
  b.node->set_faults(f);
  hal::Status worst = hal::Status::ok;
  auto s = b.collect(200ms, &worst);  // timeout: 3 x 20 ms
  EXPECT_EQ(worst, hal::Status::not_connected);
  EXPECT_TRUE(std::any_of(s.begin(), s.end(), [](const hal::Sample& x) { return !x.valid; }));
  EXPECT_NE(b.driver->last_error().find("heartbeat lost"), std::string::npos) << b.driver->last_error();
  EXPECT_NE(b.driver->last_error().find("canudp://127.0.0.1:"), std::string::npos) << b.driver->last_error();
  b.node->set_faults({});
  auto deadline = std::chrono::steady_clock::now() + 2s;  // recovery: the next heartbeat clears the flag
  for (;;) {
    auto s2 = b.collect(20ms);
    if (!s2.empty() && s2.back().valid) break;
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << b.driver->last_error();
  }
  auto after = b.collect(100ms);
  ASSERT_GT(after.size(), 20u);
  EXPECT_TRUE(std::all_of(after.begin(), after.end(), [](const hal::Sample& x) { return x.valid; }));
}

TEST(EncoderFaults, NodeResetIsDetectedAndSetUpAgain) {
  EncoderBench b;
  if (b.real) GTEST_SKIP();
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  b.collect(50ms);
  b.node->reset_node();  // power glitch: OD defaults, pre-operational, heartbeat off
  // Defaults have no heartbeat, so the driver first sees it lost, then the boot-up... the
  // virtual node's boot-up reaches the driver and triggers the setup again.
  auto deadline = std::chrono::steady_clock::now() + 3s;
  while (b.driver->stats().setups < 2 && std::chrono::steady_clock::now() < deadline) b.collect(20ms);
  EXPECT_GE(b.driver->stats().setups, 2u) << b.driver->last_error();
  b.collect(50ms);
  EXPECT_EQ(b.node->state(), co::NmtState::operational);
  auto after = b.collect(100ms);
  EXPECT_GT(after.size(), 20u);
}

TEST(EncoderFaults, SdoAbortNamesObjectAndReason) {
  EncoderBench b;
  if (b.real) GTEST_SKIP();
  ASSERT_TRUE(b.driver->init().ok()) << b.driver->last_error();
  ASSERT_TRUE(b.driver->safe_off().ok());
  std::uint32_t v = 0;
  EXPECT_EQ(b.driver->sdo_read(0x2345, 0, v), hal::Status::error);
  EXPECT_NE(b.driver->last_error().find("SDO read 2345:00"), std::string::npos) << b.driver->last_error();
  EXPECT_NE(b.driver->last_error().find("does not exist"), std::string::npos) << b.driver->last_error();
  EXPECT_EQ(b.driver->sdo_write(0x6004, 0, 1, 4), hal::Status::error);
  EXPECT_NE(b.driver->last_error().find("read-only"), std::string::npos) << b.driver->last_error();
}

TEST(EncoderFaults, NoNodeOnTheBusTimesOutNamingTheCommand) {
  sim::instruments::VirtualEncoder silent(nullptr);  // bound but never started
  hal::MonotonicClock clock;
  drivers::CanEncoderConfig c;
  drivers::CanEncoder d(c, drivers::make_can_transport(silent.address()), clock);
  auto t0 = std::chrono::steady_clock::now();
  auto o = d.init();
  EXPECT_FALSE(o.ok());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  EXPECT_NE(o.message.find("SDO read 1000:00"), std::string::npos) << o.message;
}

TEST(SocketCan, OpensVcanWhereTheKernelHasIt) {
  if (!drivers::SocketCanTransport::kernel_supports_can())
    GTEST_SKIP() << "socket(PF_CAN) unavailable in this kernel (EAFNOSUPPORT): the datagram stand-in is tested instead";
  drivers::SocketCanTransport t("vcan0");
  auto o = t.open();
  if (!o.ok()) GTEST_SKIP() << "no vcan0: " << o.message << " (modprobe vcan; ip link add vcan0 type vcan)";
  co::CanFrame f = co::make_sync();
  EXPECT_EQ(t.send(f, drivers::deadline_in(100ms)), hal::Status::ok) << t.last_error();
}

TEST(SocketCan, DriverAndVirtualNodeOnVcan) {
  if (!drivers::SocketCanTransport::kernel_supports_can())
    GTEST_SKIP() << "socket(PF_CAN) unavailable in this kernel (EAFNOSUPPORT): the datagram stand-in is tested instead";
  sim::instruments::VirtualEncoderConfig vc;
  vc.can_interface = "vcan0";
  std::unique_ptr<sim::instruments::VirtualEncoder> node;
  try {
    node = std::make_unique<sim::instruments::VirtualEncoder>(nullptr, vc);
  } catch (const std::exception& e) {
    GTEST_SKIP() << e.what() << " (modprobe vcan; ip link add vcan0 type vcan; ip link set vcan0 up)";
  }
  node->start();
  hal::MonotonicClock clock;
  drivers::CanEncoderConfig c;
  c.heartbeat_ms = 20;
  drivers::CanEncoder d(c, drivers::make_can_transport(node->address()), clock);
  auto o = d.init();
  EXPECT_TRUE(o.ok()) << o.message;
  EXPECT_TRUE(d.safe_off().ok());
  node->stop();
}

TEST(SocketCan, VirtualNodeExplainsMissingKernelSupport) {
  if (drivers::SocketCanTransport::kernel_supports_can()) GTEST_SKIP() << "this kernel has CAN";
  sim::instruments::VirtualEncoderConfig vc;
  vc.can_interface = "vcan0";
  try {
    sim::instruments::VirtualEncoder node(nullptr, vc);
    FAIL() << "a PF_CAN node opened on a kernel without CAN";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("use the UDP stand-in"), std::string::npos) << e.what();
  }
}

TEST(SocketCan, MissingKernelSupportIsExplained) {
  if (drivers::SocketCanTransport::kernel_supports_can()) GTEST_SKIP() << "this kernel has CAN";
  drivers::SocketCanTransport t("vcan0");
  auto o = t.open();
  EXPECT_FALSE(o.ok());
  EXPECT_NE(o.message.find("use canudp://"), std::string::npos) << o.message;
}

}  // namespace
