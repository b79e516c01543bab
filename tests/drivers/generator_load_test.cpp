// The generator's load setting and the order of its commands (issue 17, item 1): the 33500
// scales its output by the OUTP:LOAD setting while every readback agrees with the setpoint, so
// the driver reads the load at every point before any setting and reads everything back before
// OUTP ON. Against the virtual 33500B, which rescales only the displayed values as the real one.
#include <gtest/gtest.h>

#include <algorithm>

#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using rheovane::testing::VirtualScpiBench;

namespace {

struct GeneratorLoad : ::testing::Test {
  VirtualScpiBench bench;
  std::unique_ptr<drivers::FunctionGenerator> fg = rheovane::testing::make_fg(bench.fg_server->address());
  void SetUp() override { ASSERT_TRUE(fg->init().ok()) << fg->last_error(); }

  // Sends one program message as a second SCPI client on its own connection (the front panel,
  // or someone's script), as the lab's LAN allows.
  void other_client_sends(const std::string& message) {
    auto link = drivers::make_scpi_link(bench.fg_server->address());
    ASSERT_TRUE(link->connect(drivers::deadline_in(drivers::Millis(500))).ok());
    ASSERT_EQ(link->send(message, drivers::deadline_in(drivers::Millis(500))), hal::Status::ok);
    std::string reply;  // a query after it: the command has run once this answers
    ASSERT_EQ(link->send("*OPC?", drivers::deadline_in(drivers::Millis(500))), hal::Status::ok);
    ASSERT_EQ(link->receive(reply, drivers::deadline_in(drivers::Millis(500))), hal::Status::ok);
    link->disconnect();
  }
  static std::ptrdiff_t index_of(const std::vector<std::string>& log, const std::string& entry) {
    auto it = std::find(log.begin(), log.end(), entry);
    return it == log.end() ? -1 : it - log.begin();
  }
};

TEST_F(GeneratorLoad, ALoadChangedByAnotherClientMidPointStopsTheNextPoint) {
  ASSERT_EQ(fg->set_sine(100.0, 0.02e-3), hal::Status::ok) << fg->last_error();  // 2 Vpp at high Z
  other_client_sends("OUTP1:LOAD 50");
  // The point in progress is unchanged (the setting rescales only the display) ...
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.02e-3, 1e-12);
  // ... but the next setpoint would double at the plate: it is refused and the output goes off.
  const hal::Outcome o = fg->set_sine(200.0, 0.02e-3);
  EXPECT_EQ(o, hal::Status::error);
  EXPECT_NE(o.message.find(":OUTP1:LOAD? reads 50 ohm, not INF"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("2 times the setpoint"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find("output switched off"), std::string::npos) << o.message;
  EXPECT_NE(o.message.find(":OUTP1:LOAD INF"), std::string::npos) << o.message;
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
  EXPECT_FALSE(bench.fg->state().output);
  EXPECT_LE(bench.fg->open_circuit_vpp(), 2.0 + 1e-9) << "no setpoint was sent at the 50-ohm setting";
  EXPECT_DOUBLE_EQ(bench.fg->state().frequency_hz, 100.0);
}

TEST_F(GeneratorLoad, AFiftyOhmLoadBeforeTheFirstPointKeepsTheOutputOff) {
  other_client_sends("OUTP1:LOAD 50");
  bench.fg->clear_command_log();
  const hal::Outcome o = fg->set_sine(100.0, 0.01e-3);
  EXPECT_EQ(o, hal::Status::error);
  EXPECT_NE(o.message.find("reads 50 ohm"), std::string::npos) << o.message;
  const auto log = bench.fg->command_log();
  EXPECT_EQ(index_of(log, "OUTP1 ON"), -1) << "the output was switched on";
  EXPECT_EQ(index_of(log, "SOUR1:VOLT 1"), -1) << "a setpoint was sent at the wrong load";
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
}

TEST_F(GeneratorLoad, OutputGoesOnOnlyAfterTheLoadAndEverySetpointReadBack) {
  bench.fg->clear_command_log();
  ASSERT_EQ(fg->set_sine(100.0, 0.02e-3), hal::Status::ok) << fg->last_error();
  const auto log = bench.fg->command_log();
  std::string all;
  for (const auto& e : log) all += e + "; ";
  const auto load_first = index_of(log, "OUTP1:LOAD?");
  const auto freq = index_of(log, "SOUR1:FREQ 100"), volt = index_of(log, "SOUR1:VOLT 2");
  const auto unit = index_of(log, "SOUR1:VOLT:UNIT?"), appl = index_of(log, "SOUR1:APPL?");
  const auto on = index_of(log, "OUTP1 ON");
  ASSERT_GE(load_first, 0) << all;
  ASSERT_GE(on, 0) << all;
  EXPECT_LT(load_first, freq) << all;  // the load is read before any setting
  const auto load_again = std::find(log.begin() + volt, log.end(), "OUTP1:LOAD?") - log.begin();
  for (auto readback : {load_again, unit, appl}) {
    EXPECT_GT(readback, volt) << all;
    EXPECT_LT(readback, on) << all;  // every readback before the output goes on
  }
}

TEST_F(GeneratorLoad, AReadbackMismatchSwitchesAnOutputThatWasOnOff) {
  ASSERT_EQ(fg->set_sine(100.0, 0.02e-3), hal::Status::ok) << fg->last_error();
  other_client_sends("SOUR1:VOLT:UNIT VRMS");
  const hal::Outcome o = fg->set_sine(100.0, 0.03e-3);
  EXPECT_EQ(o, hal::Status::error);
  EXPECT_NE(o.message.find("VOLT:UNIT? reads 'VRMS', not VPP"), std::string::npos) << o.message;
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
  // Set right again, the driver goes on (the unit is configured at init and after a reconnect).
  other_client_sends("SOUR1:VOLT:UNIT VPP");
  EXPECT_EQ(fg->set_sine(100.0, 0.03e-3), hal::Status::ok) << fg->last_error();
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.03e-3, 1e-12);
}

}  // namespace
