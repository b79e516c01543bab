// The [rig] config section: parsed with errors that name the key, and a lab rig built from it
// (here pointed at the virtual instruments, as a lab config points at the real ones).
#include <gtest/gtest.h>

#include "rheovane/drivers/hardware_rig.hpp"
#include "rheovane/sim/instruments/virtual_encoder.hpp"
#include "rheovane/sim/instruments/scpi_pty_server.hpp"
#include "rheovane/sim/instruments/virtual_laser.hpp"
#include "virtual_scpi_bench.hpp"

using namespace rheovane;

namespace {

const char* lab_config = R"(
[rig]
description = "ISC-CNR vane rheometer"
[rig.shaker]
address = "@FG@"
dialect = "keysight-33500b"
max_vpp = 8
calibration = [[10.0, 0.012], [100.0, 0.010], [1000.0, 0.006]]
[rig.supply]
address = "@PSU@"
dialect = "rigol-dp832"
ovp_v = 3.5
ocp_a = 0.8
[rig.laser]
device = "@PTY@"
measuring_range_mm = 10
[rig.encoder]
address = "@CAN@"
node = 1
)";

std::string substitute(std::string s, const std::string& key, const std::string& value) {
  auto at = s.find(key);
  if (at != std::string::npos) s.replace(at, key.size(), value);
  return s;
}

TEST(HardwareRig, ConfigErrorsNameTheKey) {
  auto bad = toml::parse("[rig.shaker]\naddress = \"tcp://1.2.3.4:5025\"\ncalibraton = []\n");
  try {
    drivers::parse_rig_config(*bad["rig"].as_table(), "lab.toml");
    FAIL() << "typo accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lab.toml [rig.shaker].calibraton: unknown key"), std::string::npos) << e.what();
  }
  auto no_cal = toml::parse("[rig.shaker]\naddress = \"tcp://1.2.3.4:5025\"\n");
  EXPECT_THROW(drivers::parse_rig_config(*no_cal["rig"].as_table(), "lab.toml"), std::invalid_argument);
  EXPECT_THROW(drivers::make_scpi_link("gpib://7"), std::invalid_argument);
}

TEST(HardwareRig, TheRemovedIld1401WordsOptionIsAConfigErrorNamingTheWayOut) {
  // 12-bit words only come with the ILD1401 protocol's other frames: the option could only
  // fail at start-up or scale Delta Z wrong, so it is refused with the way out.
  auto cfg = toml::parse("[rig.shaker]\naddress = \"tcp://1.2.3.4:5025\"\ncalibration = [[10.0, 0.01], [100.0, 0.01]]\n"
                         "[rig.supply]\naddress = \"tcp://1.2.3.4:5555\"\n"
                         "[rig.laser]\ndevice = \"/dev/ttyUSB0\"\nild1401_words = true\n"
                         "[rig.encoder]\naddress = \"can://can0\"\n");
  try {
    drivers::parse_rig_config(*cfg["rig"].as_table(), "lab.toml");
    FAIL() << "ild1401_words accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("lab.toml [rig.laser].ild1401_words: removed"), std::string::npos) << what;
    EXPECT_NE(what.find("switch the sensor to the ILD1402 protocol"), std::string::npos) << what;
  }
}

TEST(HardwareRig, BuildsAndInitialisesEveryDriverFromTheConfig) {
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::VirtualLaser laser(bench.host.get());
  sim::instruments::VirtualEncoder encoder(bench.host.get());
  laser.start();
  encoder.start();
  std::string text = substitute(substitute(substitute(substitute(lab_config, "@FG@", bench.fg_server->address()), "@PSU@", bench.psu_server->address()),
                               "@PTY@", laser.device_path()),
                          "@CAN@", encoder.address());
  auto table = toml::parse(text);
  auto config = drivers::parse_rig_config(*table["rig"].as_table(), "lab.toml");
  EXPECT_EQ(config.supply.ocp_a, 0.8);
  auto rig = drivers::make_hardware_rig(config);
  EXPECT_NE(rig->description().find("ISC-CNR vane rheometer (shaker tcp://127.0.0.1:"), std::string::npos)
      << rig->description();
  EXPECT_EQ(rig->shaker().set_sine(100.0, 0.01e-3), hal::Status::ok);
  EXPECT_TRUE(bench.rig->shaker_state().output_on);
  EXPECT_TRUE(rig->safe_off_all().ok());
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
  rig.reset();
  laser.stop();
  encoder.stop();
}

TEST(HardwareRig, SerialScpiLinkToAnRs232Supply) {
  // The DP832 over its RS232 port: SerialStream on a pty, same driver, same dialect.
  rheovane::testing::VirtualScpiBench bench;
  sim::instruments::ScpiPtyServer pty(*bench.psu);
  pty.start();
  drivers::DcSupplyConfig c;
  c.timing = rheovane::testing::fast_timing();
  drivers::DcSupply psu(c, drivers::make_scpi_link(pty.address(9600)));
  auto o = psu.init();
  ASSERT_TRUE(o.ok()) << o.message;
  EXPECT_NE(psu.endpoint().find("serial:///dev/pts/"), std::string::npos) << psu.endpoint();
  ASSERT_EQ(psu.set_voltage(2.5), hal::Status::ok) << psu.last_error();
  ASSERT_EQ(psu.set_output(true), hal::Status::ok) << psu.last_error();
  hal::MotorReadback m;
  ASSERT_EQ(psu.measure(m), hal::Status::ok) << psu.last_error();
  EXPECT_NEAR(m.voltage_v, 2.5, 1e-9);
  EXPECT_TRUE(psu.safe_off().ok()) << psu.last_error();
  pty.stop();
}

}  // namespace
