// The motor supply's current limit and over-current protection (issue 17, item 6), against
// virtual supplies whose OCP works as each model's does and whose load draws an inrush at
// switch-on: the DP832 (a trip level of its own, compared with what flows) and the E36312A (no
// level: it trips when the output has been at the current limit for longer than its delay).
#include <gtest/gtest.h>

#include <chrono>

#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

// One virtual supply of the given model on loopback, its channel 1 driving a FakeRig motor
// (a 10-ohm winding: 0.3 A at 3 V, four times that for 30 ms after switch-on).
struct SupplyBench {
  rheovane::testing::FakeRig* rig = nullptr;
  std::unique_ptr<sim::instruments::RigHost> host;
  std::unique_ptr<sim::instruments::VirtualDcSupply> psu;
  std::unique_ptr<sim::instruments::ScpiTcpServer> server;

  explicit SupplyBench(sim::instruments::SupplyModel model) {
    auto r = std::make_unique<rheovane::testing::FakeRig>();
    rig = r.get();
    host = std::make_unique<sim::instruments::RigHost>(std::move(r));
    psu = std::make_unique<sim::instruments::VirtualDcSupply>(host.get(), model);
    server = std::make_unique<sim::instruments::ScpiTcpServer>(*psu);
    host->start();
    server->start();
  }
  ~SupplyBench() {
    server->stop();
    host->stop();
  }
  std::unique_ptr<drivers::DcSupply> driver(const std::string& dialect, double ocp_delay_s = 0.1) {
    drivers::DcSupplyConfig c;
    c.dialect = dialect;
    c.name = "motor supply (" + dialect + ")";
    c.ocp_delay_s = ocp_delay_s;
    c.timing = rheovane::testing::fast_timing();
    return std::make_unique<drivers::DcSupply>(c, drivers::make_scpi_link(server->address()));
  }
  // Asks for the output state until `until` (an event: the supply looks at its OCP at each
  // command); true if it read on every time.
  static bool stays_on(drivers::DcSupply& psu, Clock::duration d) {
    const auto end = Clock::now() + d;
    while (Clock::now() < end) {
      hal::MotorReadback m;
      if (psu.measure(m) != hal::Status::ok || !m.output_on) return false;
      std::this_thread::sleep_for(5ms);
    }
    return true;
  }
};

TEST(SupplyProtection, E36312aInrushDoesNotTripTheOcpThroughTheDelayTheDriverSets) {
  SupplyBench b(sim::instruments::SupplyModel::keysight_e36312a);
  auto psu = b.driver("keysight-e36312a");
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  auto ch = b.psu->channel(1);
  EXPECT_TRUE(ch.ocp_on);
  EXPECT_DOUBLE_EQ(ch.ocp_delay_s, 0.1);
  EXPECT_DOUBLE_EQ(ch.current_a, 1.0);  // until a limit is set, the limit is ocp_a, not the 5 A rating
  ASSERT_EQ(psu->set_current_limit(0.5), hal::Status::ok) << psu->last_error();
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok) << psu->last_error();
  ASSERT_EQ(psu->set_output(true), hal::Status::ok) << psu->last_error();
  // 1.2 A of inrush against a 0.5 A limit: 30 ms in constant current, shorter than the delay.
  EXPECT_TRUE(SupplyBench::stays_on(*psu, 200ms)) << "the inrush tripped the OCP";
  EXPECT_FALSE(b.psu->channel(1).tripped);
  EXPECT_TRUE(b.rig->motor_state().output_on);
  EXPECT_TRUE(psu->safe_off().ok()) << psu->last_error();
}

TEST(SupplyProtection, E36312aStalledMotorStillTripsOnceTheDelayHasPassed) {
  SupplyBench b(sim::instruments::SupplyModel::keysight_e36312a);
  auto psu = b.driver("keysight-e36312a");
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  ASSERT_EQ(psu->set_current_limit(0.2), hal::Status::ok) << psu->last_error();  // below the 0.3 A it runs at
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok) << psu->last_error();
  const auto t0 = Clock::now();
  ASSERT_EQ(psu->set_output(true), hal::Status::ok) << psu->last_error();
  EXPECT_FALSE(SupplyBench::stays_on(*psu, 2s)) << "a motor held at the limit never tripped the OCP";
  EXPECT_GE(Clock::now() - t0, 90ms) << "tripped before the delay";
  EXPECT_TRUE(b.psu->channel(1).tripped);
  EXPECT_FALSE(b.rig->motor_state().output_on);
}

TEST(SupplyProtection, Dp832LimitSitsAtTheOcpLevelBeforeTheFirstSwitchOn) {
  // The supply powers up with its full-rating limit: the inrush it lets through would exceed
  // the 1 A OCP level. The driver sets the limit to ocp_a before arming, so it does not.
  SupplyBench b(sim::instruments::SupplyModel::rigol_dp832);
  auto psu = b.driver("rigol-dp832");
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  auto ch = b.psu->channel(1);
  EXPECT_TRUE(ch.ocp_on);
  EXPECT_DOUBLE_EQ(ch.ocp_a, 1.0);
  EXPECT_DOUBLE_EQ(ch.current_a, 1.0);
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok) << psu->last_error();
  ASSERT_EQ(psu->set_output(true), hal::Status::ok) << psu->last_error();
  EXPECT_TRUE(SupplyBench::stays_on(*psu, 100ms)) << "the inrush tripped the OCP";
  EXPECT_TRUE(psu->safe_off().ok()) << psu->last_error();
}

TEST(SupplyProtection, TheCurrentLimitIsSentAgainAfterAPowerCycle) {
  SupplyBench b(sim::instruments::SupplyModel::keysight_e36312a);
  auto psu = b.driver("keysight-e36312a");
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  ASSERT_EQ(psu->set_current_limit(0.5), hal::Status::ok) << psu->last_error();
  b.psu->handle_line("*RST");  // back to 5 A, OCP off, no delay
  b.server->drop_connections();
  std::this_thread::sleep_for(120ms);  // the server's session notices the drop
  hal::MotorReadback m;
  (void)psu->measure(m);  // fails on the dead link
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok) << psu->last_error();
  auto ch = b.psu->channel(1);
  EXPECT_DOUBLE_EQ(ch.current_a, 0.5);
  EXPECT_DOUBLE_EQ(ch.ocp_delay_s, 0.1);
  EXPECT_TRUE(ch.ocp_on);
}

TEST(SupplyProtection, AnOcpDelayTheModelCannotTakeIsAConfigError) {
  SupplyBench b(sim::instruments::SupplyModel::keysight_e36312a);
  try {
    (void)b.driver("keysight-e36312a", 0.5);
    FAIL() << "0.5 s accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ocp_delay_s 0.5 is outside 0..0.255 s"), std::string::npos) << e.what();
  }
}

}  // namespace
