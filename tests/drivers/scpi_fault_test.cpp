// Fault tests for the SCPI drivers against the virtual instruments: each fault gives a clear
// report naming instrument, endpoint and command, never a hang past the deadline, and the
// driver recovers once the fault clears.
#include <gtest/gtest.h>

#include <chrono>

#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using rheovane::testing::VirtualScpiBench;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct FgFault : ::testing::Test {
  VirtualScpiBench bench;
  std::unique_ptr<drivers::FunctionGenerator> fg = rheovane::testing::make_fg(bench.fg_server->address());
  void SetUp() override { ASSERT_TRUE(fg->init().ok()) << fg->last_error(); }
};

TEST_F(FgFault, LateReplyTimesOutAtTheDeadlineAndRecovers) {
  sim::instruments::LinkFaults f;
  f.reply_delay = std::chrono::milliseconds(1000);  // reply_timeout is 300 ms
  bench.fg_server->set_faults(f);
  auto t0 = Clock::now();
  hal::ShakerReadback rb;
  EXPECT_EQ(fg->readback(rb), hal::Status::timeout);
  EXPECT_LT(seconds_since(t0), 0.8);
  const std::string& e = fg->last_error();
  EXPECT_NE(e.find("shaker generator"), std::string::npos) << e;
  EXPECT_NE(e.find(bench.fg_server->address()), std::string::npos) << e;
  EXPECT_NE(e.find(":SOUR1:APPL?"), std::string::npos) << e;
  EXPECT_NE(e.find("no reply within 300 ms"), std::string::npos) << e;
  bench.fg_server->set_faults({});
  ASSERT_EQ(fg->readback(rb), hal::Status::ok) << fg->last_error();  // reconnects; the late reply is gone
  EXPECT_FALSE(rb.output_on);
}

TEST_F(FgFault, InstrumentErrorFailsTheCommandAndNamesIt) {
  sim::instruments::LinkFaults f;
  f.error_on = "[SOURce#]:FREQuency";
  f.error_code = -221;
  f.error_message = "Settings conflict";
  bench.fg_server->set_faults(f);
  EXPECT_EQ(fg->set_sine(100.0, 0.01e-3), hal::Status::error);
  EXPECT_NE(fg->last_error().find(":SOUR1:FREQ 100"), std::string::npos) << fg->last_error();
  EXPECT_NE(fg->last_error().find("-221,\"Settings conflict\""), std::string::npos) << fg->last_error();
  EXPECT_FALSE(bench.rig->shaker_state().output_on);  // never switched on after a failed setting
  bench.fg_server->set_faults({});
  EXPECT_EQ(fg->set_sine(100.0, 0.01e-3), hal::Status::ok) << fg->last_error();
  EXPECT_TRUE(fg->safe_off().ok());
}

TEST_F(FgFault, DisconnectMidSessionReconnects) {
  sim::instruments::LinkFaults f;
  f.disconnect_after = 1;
  bench.fg_server->set_faults(f);
  int before = bench.fg_server->connections_accepted();
  hal::ShakerReadback rb;
  hal::Outcome first = fg->readback(rb);  // APPL? answered, then the link drops before OUTP1?
  EXPECT_NE(first, hal::Status::ok);
  EXPECT_EQ(fg->readback(rb), hal::Status::ok) << fg->last_error();
  EXPECT_GT(bench.fg_server->connections_accepted(), before);
  EXPECT_GE(fg->session().reconnects(), 1);
}

TEST_F(FgFault, PowerCycledGeneratorIsConfiguredAgainAfterReconnect) {
  // The generator reboots (LOAD back to 50 ohm, which would double the plate amplitude) and
  // the link drops: the next setpoint must restore OUTP:LOAD INF first.
  const int before = bench.fg_server->connections_accepted();
  bench.fg->handle_line("*RST");
  bench.fg_server->drop_connections();
  // The driver meets the dead link on an exchange (at once, or once the server's close has
  // reached its socket) and reconnects: wait for that reconnection itself, with a deadline.
  hal::ShakerReadback rb;
  const auto deadline = Clock::now() + std::chrono::seconds(3);
  while (bench.fg_server->connections_accepted() == before && Clock::now() < deadline) {
    (void)fg->readback(rb);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(bench.fg_server->connections_accepted(), before) << "no reconnection within 3 s: " << fg->last_error();
  ASSERT_EQ(fg->set_sine(100.0, 0.02e-3), hal::Status::ok) << fg->last_error();
  EXPECT_EQ(bench.fg->state().load_ohm, 9.9e37);
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.02e-3, 1e-12);
  EXPECT_TRUE(fg->safe_off().ok());
}

TEST_F(FgFault, GarbledReplyIsReportedNotBelieved) {
  sim::instruments::LinkFaults f;
  f.garble_probability = 1.0;
  bench.fg_server->set_faults(f);
  hal::ShakerReadback rb;
  EXPECT_NE(fg->readback(rb), hal::Status::ok);
  EXPECT_NE(fg->last_error().find("APPL?"), std::string::npos) << fg->last_error();
  bench.fg_server->set_faults({});
  EXPECT_EQ(fg->readback(rb), hal::Status::ok) << fg->last_error();
}

TEST_F(FgFault, DroppedReplyTimesOut) {
  sim::instruments::LinkFaults f;
  f.drop_probability = 1.0;
  bench.fg_server->set_faults(f);
  auto t0 = Clock::now();
  // The first exchange of a point is the load check, before any setting: never answered.
  EXPECT_EQ(fg->set_sine(100.0, 0.01e-3), hal::Status::timeout);
  EXPECT_LT(seconds_since(t0), 0.8);
  EXPECT_NE(fg->last_error().find(":OUTP1:LOAD?"), std::string::npos) << fg->last_error();
  EXPECT_NE(fg->last_error().find("no reply within 300 ms"), std::string::npos) << fg->last_error();
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
}

TEST_F(FgFault, UnpluggedInstrumentBacksOffAndSafeOffReportsQuickly) {
  sim::instruments::LinkFaults f;
  f.refuse_connections = true;
  bench.fg_server->set_faults(f);
  bench.fg_server->drop_connections();
  auto t0 = Clock::now();
  hal::Outcome o = fg->safe_off();
  EXPECT_FALSE(o.ok());
  EXPECT_NE(o.message.find("switch the amplifier off by hand"), std::string::npos) << o.message;
  EXPECT_LT(seconds_since(t0), 3.0);
  // While backing off, calls fail fast without touching the wire.
  hal::ShakerReadback rb;
  auto t1 = Clock::now();
  for (int i = 0; i < 5; ++i) EXPECT_NE(fg->readback(rb), hal::Status::ok);
  EXPECT_LT(seconds_since(t1), 2.0);
  bench.fg_server->set_faults({});
  auto deadline = Clock::now() + std::chrono::seconds(2);
  hal::Outcome s = hal::Outcome::failure(hal::Status::error, "not tried");
  while (Clock::now() < deadline && (s = fg->readback(rb)) != hal::Status::ok)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(s, hal::Status::ok) << fg->last_error();
}

TEST(PsuFault, OvpTripOnTheInstrumentIsSeenInTheReadback) {
  VirtualScpiBench bench;
  auto psu = rheovane::testing::make_psu(bench.psu_server->address());
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok);
  ASSERT_EQ(psu->set_output(true), hal::Status::ok);
  // Someone lowers the OVP at the front panel: the supply trips its output.
  bench.psu->handle_line(":SOUR1:VOLT:PROT 2.5");
  hal::MotorReadback m;
  ASSERT_EQ(psu->measure(m), hal::Status::ok);
  EXPECT_FALSE(m.output_on);
  EXPECT_FALSE(bench.rig->motor_state().output_on || bench.psu->channel(1).output);
}

TEST(PsuFault, PowerCycledSupplyIsReArmedBeforeTheMotorRuns) {
  VirtualScpiBench bench;
  auto psu = rheovane::testing::make_psu(bench.psu_server->address());
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  ASSERT_TRUE(bench.psu->channel(1).ovp_on);
  const int before = bench.psu_server->connections_accepted();
  bench.psu->handle_line("*RST");  // power glitch: protections off
  bench.psu_server->drop_connections();
  // As for the generator: wait for the driver's reconnection itself, with a deadline.
  hal::MotorReadback m;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (bench.psu_server->connections_accepted() == before && std::chrono::steady_clock::now() < deadline) {
    (void)psu->measure(m);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(bench.psu_server->connections_accepted(), before) << "no reconnection within 3 s: " << psu->last_error();
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok) << psu->last_error();
  ASSERT_EQ(psu->set_output(true), hal::Status::ok) << psu->last_error();
  EXPECT_TRUE(bench.psu->channel(1).ovp_on);
  EXPECT_DOUBLE_EQ(bench.psu->channel(1).ovp_v, 3.5);
  EXPECT_TRUE(bench.psu->channel(1).ocp_on);
  EXPECT_TRUE(psu->safe_off().ok());
}

TEST(PsuFault, ConnectionRefusedNamesTheEndpoint) {
  auto psu = rheovane::testing::make_psu("tcp://127.0.0.1:1");
  auto o = psu->init();
  EXPECT_FALSE(o.ok());
  EXPECT_NE(o.message.find("motor supply (Rigol DP832) at tcp://127.0.0.1:1"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("cannot connect"), std::string::npos) << o.message;
}

}  // namespace
