// Each SCPI driver's failure, as the hal::Outcome a caller gets: it names the instrument, the
// endpoint, what was asked and what the device said (SYST:ERR? text, the reply deadline, the
// calibration table's range, a readback that disagrees with the setpoint and by how much).
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using rheovane::testing::VirtualScpiBench;

namespace {

void expect_contains(const hal::Outcome& o, const std::vector<std::string>& parts) {
  for (const auto& p : parts) EXPECT_NE(o.message.find(p), std::string::npos) << "wanted: " << p << "\ngot: " << o;
}

struct Generator : ::testing::Test {
  VirtualScpiBench bench;
  std::unique_ptr<drivers::FunctionGenerator> fg = rheovane::testing::make_fg(bench.fg_server->address());
  void SetUp() override { ASSERT_TRUE(fg->init().ok()) << fg->last_error(); }
};

TEST_F(Generator, ScpiErrorNamesTheAskTheCommandAndTheDevicesText) {
  sim::instruments::LinkFaults f;
  f.error_on = "[SOURce#]:VOLTage";
  f.error_code = -222;
  f.error_message = "Data out of range";
  bench.fg_server->set_faults(f);
  const hal::Outcome o = fg->set_sine(100.0, 0.02e-3);
  EXPECT_EQ(o, hal::Status::error);
  expect_contains(o, {"shaker generator (Keysight 33500B) at " + bench.fg_server->address(),
                      "set sine 100 Hz, 0.02 mm", "command ':SOUR1:VOLT 2'", "[-222,\"Data out of range\"]"});
  EXPECT_EQ(fg->last_error(), o.message);
}

TEST_F(Generator, TimeoutNamesTheReplyDeadline) {
  sim::instruments::LinkFaults f;
  f.reply_delay = std::chrono::milliseconds(1000);  // reply_timeout is 300 ms
  bench.fg_server->set_faults(f);
  hal::ShakerReadback rb;
  const hal::Outcome o = fg->readback(rb);
  EXPECT_EQ(o, hal::Status::timeout);
  expect_contains(o, {bench.fg_server->address(), "read back", "command ':SOUR1:APPL?'", "no reply within 300 ms"});
}

TEST_F(Generator, OutsideTheCalibrationTableNamesItsRange) {
  const hal::Outcome o = fg->set_sine(1500.0, 0.01e-3);
  EXPECT_EQ(o, hal::Status::out_of_range);
  expect_contains(o, {"shaker generator (Keysight 33500B) at " + bench.fg_server->address(),
                      "set sine 1500 Hz, 0.01 mm", "no calibration at 1500 Hz (table covers 10-1000 Hz)"});
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
}

TEST_F(Generator, AmplitudeAboveTheVoltageLimitSaysWhatItNeeds) {
  const hal::Outcome o = fg->set_sine(1000.0, 1e-3);  // 1 mm / 0.006 mm per Vpp = 166.7 Vpp
  EXPECT_EQ(o, hal::Status::out_of_range);
  expect_contains(o, {"set sine 1000 Hz, 1 mm", "needs 166.7 Vpp, above the limit 10 Vpp"});
}

// A generator that answers from a script: here, an APPL? readback 5 % below the setpoint.
class ScriptedGenerator final : public drivers::ScpiLink {
 public:
  explicit ScriptedGenerator(std::string apply) : apply_(std::move(apply)) {}
  hal::Outcome connect(drivers::Deadline) override {
    open_ = true;
    return {};
  }
  void disconnect() override { open_ = false; }
  [[nodiscard]] bool connected() const override { return open_; }
  hal::Status send(const std::string& message, drivers::Deadline) override {
    last_ = message;
    return hal::Status::ok;
  }
  hal::Status receive(std::string& message, drivers::Deadline) override {
    if (last_ == "*IDN?") message = "Agilent Technologies,33522B,MY00000001,4.00";
    else if (last_ == "SYST:ERR?") message = "+0,\"No error\"";
    else if (last_ == ":SOUR1:APPL?") message = apply_;
    else if (last_ == ":OUTP1?") message = "1";
    else if (last_ == ":OUTP1:LOAD?") message = "+9.9E+37";
    else if (last_ == ":SOUR1:VOLT:UNIT?") message = "VPP";
    else return hal::Status::timeout;
    return hal::Status::ok;
  }
  void flush_input() override {}
  [[nodiscard]] std::string endpoint() const override { return "script://generator"; }
  [[nodiscard]] std::string last_error() const override { return {}; }

 private:
  std::string apply_, last_;
  bool open_ = false;
};

TEST(GeneratorReadback, ADisagreeingReadbackSaysByHowMuch) {
  drivers::FunctionGeneratorConfig c;
  c.calibration = rheovane::testing::test_calibration();  // 0.010 mm/Vpp at 100 Hz: 0.02 mm is 2 Vpp
  drivers::FunctionGenerator fg(
      c, std::make_unique<ScriptedGenerator>("\"SIN +1.000000000000000E+02,+1.900000000000000E+00,+0.0E+00\""));
  ASSERT_TRUE(fg.init().ok()) << fg.last_error();
  const hal::Outcome o = fg.set_sine(100.0, 0.02e-3);
  EXPECT_EQ(o, hal::Status::error);
  expect_contains(o, {"shaker generator (Keysight 33500B) at script://generator", "set sine 100 Hz, 0.02 mm",
                      "for the setpoint SIN 100 Hz, 2 Vpp", "amplitude off by -0.1 Vpp (-5 %)",
                      "output switched off"});
  EXPECT_EQ(o.message.find("frequency off"), std::string::npos) << o;
}

TEST(SupplyDetail, ScpiErrorNamesTheAskTheCommandAndTheDevicesText) {
  VirtualScpiBench bench;
  auto psu = rheovane::testing::make_psu(bench.psu_server->address());
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  sim::instruments::LinkFaults f;
  f.error_on = "[SOURce#]:VOLTage";
  f.error_code = -222;
  f.error_message = "Data out of range";
  bench.psu_server->set_faults(f);
  const hal::Outcome o = psu->set_voltage(3.0);
  EXPECT_EQ(o, hal::Status::error);
  expect_contains(o, {"motor supply (Rigol DP832) at " + bench.psu_server->address(), "set voltage 3 V",
                      "command ':SOUR1:VOLT 3'", "[-222,\"Data out of range\"]"});
}

TEST(SupplyDetail, RefusedSetpointNamesTheLimitAndTheOvp) {
  VirtualScpiBench bench;
  auto psu = rheovane::testing::make_psu(bench.psu_server->address());
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  const hal::Outcome v = psu->set_voltage(3.5);
  EXPECT_EQ(v, hal::Status::out_of_range);
  expect_contains(v, {"motor supply (Rigol DP832) at " + bench.psu_server->address(), "set voltage 3.5 V",
                      "outside 0..3.5 V", "OVP 3.5 V"});
  const hal::Outcome i = psu->set_current_limit(5.0);
  EXPECT_EQ(i, hal::Status::out_of_range);
  expect_contains(i, {"set current limit 5 A", "outside 0..1 A (the OCP armed at init)"});
}

TEST(SupplyDetail, TimeoutNamesTheMeasurementAndTheDeadline) {
  VirtualScpiBench bench;
  auto psu = rheovane::testing::make_psu(bench.psu_server->address());
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  sim::instruments::LinkFaults f;
  f.reply_delay = std::chrono::milliseconds(1000);
  bench.psu_server->set_faults(f);
  hal::MotorReadback m;
  const hal::Outcome o = psu->measure(m);
  EXPECT_EQ(o, hal::Status::timeout);
  expect_contains(o, {bench.psu_server->address(), "measure", "command ':MEAS:VOLT? CH1'", "no reply within 300 ms"});
}

}  // namespace
