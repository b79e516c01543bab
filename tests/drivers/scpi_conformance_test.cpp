// Conformance suites for FunctionGenerator and DcSupply. Each runs against the virtual
// instrument on loopback, or against a real one when RHEOVANE_FG_ADDRESS / RHEOVANE_PSU_ADDRESS
// is set (e.g. RHEOVANE_FG_ADDRESS=tcp://192.168.0.20:5025). With a real shaker chain attached
// the shaker is driven at small amplitude: disconnect the amplifier first.
#include <gtest/gtest.h>

#include <cmath>

#include "virtual_scpi_bench.hpp"

using namespace rheovane;
using rheovane::testing::VirtualScpiBench;

namespace {

class FunctionGeneratorConformance : public ::testing::Test {
 protected:
  void SetUp() override {
    auto real = rheovane::testing::real_target("RHEOVANE_FG_ADDRESS");
    if (!real) bench_ = std::make_unique<VirtualScpiBench>();
    fg_ = rheovane::testing::make_fg(real ? *real : bench_->fg_server->address());
    auto o = fg_->init();
    ASSERT_TRUE(o.ok()) << o.message;
  }
  void TearDown() override {
    if (fg_) {
      EXPECT_TRUE(fg_->safe_off().ok()) << fg_->last_error();
    }
  }
  std::unique_ptr<VirtualScpiBench> bench_;
  std::unique_ptr<drivers::FunctionGenerator> fg_;
};

TEST_F(FunctionGeneratorConformance, IdentifiesAndStartsWithOutputOff) {
  EXPECT_FALSE(fg_->identity().model.empty());
  hal::ShakerReadback rb;
  ASSERT_EQ(fg_->readback(rb), hal::Status::ok) << fg_->last_error();
  EXPECT_FALSE(rb.output_on);
}

TEST_F(FunctionGeneratorConformance, SineSetpointReadsBackThroughTheCalibration) {
  // 50 Hz: between the 10 Hz (0.012 mm/Vpp) and 100 Hz (0.010) rows -> 0.011111 mm/Vpp.
  ASSERT_EQ(fg_->set_sine(50.0, 0.02e-3), hal::Status::ok) << fg_->last_error();
  hal::ShakerReadback rb;
  ASSERT_EQ(fg_->readback(rb), hal::Status::ok) << fg_->last_error();
  EXPECT_TRUE(rb.output_on);
  EXPECT_DOUBLE_EQ(rb.frequency_hz, 50.0);
  EXPECT_NEAR(rb.amplitude_m, 0.02e-3, 1e-12);
  if (!bench_) return;  // a real generator: its own display is the check
  // On the wire: 0.02 mm / 0.011111 mm/Vpp = 1.8 Vpp at the amplifier's high-impedance input. A
  // driver whose calibration and its inverse were wrong together would still pass the readback.
  EXPECT_NEAR(bench_->fg->open_circuit_vpp(), 1.8, 1e-6);
  const auto st = bench_->fg->state();
  EXPECT_EQ(st.function, "SIN");
  EXPECT_DOUBLE_EQ(st.frequency_hz, 50.0);
  EXPECT_TRUE(st.output);
}

TEST_F(FunctionGeneratorConformance, OffSwitchesTheOutputOff) {
  ASSERT_EQ(fg_->set_sine(100.0, 0.01e-3), hal::Status::ok) << fg_->last_error();
  ASSERT_EQ(fg_->off(), hal::Status::ok) << fg_->last_error();
  hal::ShakerReadback rb;
  ASSERT_EQ(fg_->readback(rb), hal::Status::ok);
  EXPECT_FALSE(rb.output_on);
}

TEST_F(FunctionGeneratorConformance, RefusesSetpointsOutsideCalibrationOrLimits) {
  EXPECT_EQ(fg_->set_sine(5.0, 0.01e-3), hal::Status::out_of_range);  // below the table
  EXPECT_NE(fg_->last_error().find("no calibration at 5 Hz"), std::string::npos) << fg_->last_error();
  EXPECT_EQ(fg_->set_sine(1000.0, 1e-3), hal::Status::out_of_range);  // 166 Vpp
  EXPECT_NE(fg_->last_error().find("above the limit"), std::string::npos) << fg_->last_error();
  EXPECT_EQ(fg_->set_sine(std::nan(""), 1e-6), hal::Status::out_of_range);
  hal::ShakerReadback rb;
  ASSERT_EQ(fg_->readback(rb), hal::Status::ok);
  EXPECT_FALSE(rb.output_on);
}

class DcSupplyConformance : public ::testing::Test {
 protected:
  void SetUp() override {
    auto real = rheovane::testing::real_target("RHEOVANE_PSU_ADDRESS");
    if (!real) bench_ = std::make_unique<VirtualScpiBench>();
    psu_ = rheovane::testing::make_psu(real ? *real : bench_->psu_server->address());
    auto o = psu_->init();
    ASSERT_TRUE(o.ok()) << o.message;
  }
  void TearDown() override {
    if (psu_) {
      EXPECT_TRUE(psu_->safe_off().ok()) << psu_->last_error();
    }
  }
  std::unique_ptr<VirtualScpiBench> bench_;
  std::unique_ptr<drivers::DcSupply> psu_;
};

TEST_F(DcSupplyConformance, VoltageAndOutputReadBack) {
  ASSERT_EQ(psu_->set_current_limit(0.5), hal::Status::ok) << psu_->last_error();
  ASSERT_EQ(psu_->set_voltage(3.0), hal::Status::ok) << psu_->last_error();
  ASSERT_EQ(psu_->set_output(true), hal::Status::ok) << psu_->last_error();
  hal::MotorReadback m;
  ASSERT_EQ(psu_->measure(m), hal::Status::ok) << psu_->last_error();
  EXPECT_TRUE(m.output_on);
  EXPECT_NEAR(m.voltage_v, 3.0, 0.05);
  ASSERT_EQ(psu_->set_output(false), hal::Status::ok);
  ASSERT_EQ(psu_->measure(m), hal::Status::ok);
  EXPECT_FALSE(m.output_on);
}

TEST_F(DcSupplyConformance, RefusesVoltageAtOrAboveOvp) {
  EXPECT_EQ(psu_->set_voltage(3.5), hal::Status::out_of_range);
  EXPECT_NE(psu_->last_error().find("OVP"), std::string::npos);
  EXPECT_EQ(psu_->set_current_limit(5.0), hal::Status::out_of_range);
}

}  // namespace

// --- virtual-instrument checks (what reached the emulated hardware) ---------------------

TEST(VirtualScpiInstruments, ShakerSetpointMovesTheVirtualPlate) {
  VirtualScpiBench bench;
  auto fg = rheovane::testing::make_fg(bench.fg_server->address());
  ASSERT_TRUE(fg->init().ok()) << fg->last_error();
  ASSERT_EQ(fg->set_sine(100.0, 0.03e-3), hal::Status::ok) << fg->last_error();
  auto s = bench.rig->shaker_state();
  EXPECT_TRUE(s.output_on);
  EXPECT_DOUBLE_EQ(s.frequency_hz, 100.0);
  EXPECT_NEAR(s.amplitude_m, 0.03e-3, 1e-12);
  EXPECT_EQ(bench.fg->state().load_ohm, 9.9e37);  // the driver set OUTP:LOAD INF
  ASSERT_TRUE(fg->safe_off().ok());
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
}

TEST(VirtualScpiInstruments, FiftyOhmLoadSettingDoublesThePlateAmplitude) {
  // Why the driver sends OUTP:LOAD INF: the amplifier input is high impedance.
  VirtualScpiBench bench;
  auto reply = bench.fg->handle_line("FREQ 100;VOLT 1;OUTP ON");
  EXPECT_FALSE(reply);
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 2 * 0.010e-3, 1e-12);
  bench.fg->handle_line("OUTP:LOAD INF;:VOLT 1");
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.010e-3, 1e-12);
}

TEST(VirtualScpiInstruments, LoadSettingRescalesTheDisplayNotTheOutput) {
  // As the 33500: changing the load setting keeps the voltage at the connector and rescales the
  // displayed and queried amplitude, so APPL? agrees with whatever VOLT is sent next.
  VirtualScpiBench bench;
  bench.fg->handle_line("OUTP:LOAD INF;:FREQ 100;VOLT 2;OUTP ON");
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.020e-3, 1e-12);
  bench.fg->handle_line("OUTP:LOAD 50");
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.020e-3, 1e-12);  // the output is unchanged
  EXPECT_NEAR(std::stod(*bench.fg->handle_line("VOLT?")), 1.0, 1e-12);  // the display halves
  bench.fg->handle_line("VOLT 2");  // the same setpoint, sent at the 50-ohm setting
  EXPECT_NEAR(bench.rig->shaker_state().amplitude_m, 0.040e-3, 1e-12);  // doubles at the plate
  EXPECT_NE(bench.fg->handle_line("APPL?")->find("+2.000000000000000E+00"), std::string::npos);  // and reads 2
}

TEST(VirtualScpiInstruments, MotorVoltageReachesTheRig) {
  VirtualScpiBench bench;
  auto psu = rheovane::testing::make_psu(bench.psu_server->address());
  ASSERT_TRUE(psu->init().ok()) << psu->last_error();
  ASSERT_EQ(psu->set_voltage(3.0), hal::Status::ok);
  ASSERT_EQ(psu->set_output(true), hal::Status::ok);
  EXPECT_DOUBLE_EQ(bench.rig->motor_state().voltage_v, 3.0);
  EXPECT_TRUE(bench.rig->motor_state().output_on);
  hal::MotorReadback m;
  ASSERT_EQ(psu->measure(m), hal::Status::ok);
  EXPECT_NEAR(m.current_a, 0.3, 1e-9);  // FakeRig winding: 10 ohm
  auto ch = bench.psu->channel(1);
  EXPECT_TRUE(ch.ovp_on);
  EXPECT_DOUBLE_EQ(ch.ovp_v, 3.5);
  ASSERT_TRUE(psu->safe_off().ok());
  EXPECT_FALSE(bench.rig->motor_state().output_on);
}

TEST(VirtualScpiInstruments, UnknownHeaderQueuesAnErrorLikeTheRealOne) {
  VirtualScpiBench bench;
  EXPECT_FALSE(bench.fg->handle_line("FROB 3"));
  EXPECT_EQ(*bench.fg->handle_line("SYST:ERR?"), "-113,\"Undefined header\"");
  EXPECT_EQ(*bench.fg->handle_line("SYST:ERR?"), "+0,\"No error\"");
  EXPECT_FALSE(bench.fg->handle_line("VOLT 30"));  // above 20 Vpp: clipped, and said so
  EXPECT_EQ(*bench.fg->handle_line("SYST:ERR?"), "-222,\"Data out of range;value clipped to upper limit\"");
  EXPECT_EQ(bench.fg->state().amplitude, 10.0);  // 20 Vpp open circuit = 10 Vpp displayed at 50 ohm
}
