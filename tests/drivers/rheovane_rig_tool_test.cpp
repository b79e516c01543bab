// rheovane-rig as another program would use it: start it on a scene, read the one JSON line
// of endpoints from its stdout, and connect real drivers to them.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "rheovane/drivers/can_encoder.hpp"
#include "rheovane/drivers/function_generator.hpp"
#include "rheovane/drivers/optoncdt_laser.hpp"
#include "rheovane/drivers/serial_stream.hpp"
#include "rheovane/drivers/tcp_stream.hpp"

using namespace rheovane;

TEST(RheovaneRigTool, PrintsEndpointsThatRealDriversCanUse) {
  std::string cmd = std::string("timeout 20 ") + RHEOVANE_RIG_EXE + " " RHEOVANE_SOURCE_DIR "/scenes/wire-glass.toml --duration 4";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char line[4096] = {};
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr) << "rheovane-rig printed nothing";
  auto j = nlohmann::json::parse(line);
  ASSERT_TRUE(j.contains("endpoints")) << line;
  auto ep = j["endpoints"];
  EXPECT_EQ(ep["shaker"].get<std::string>().rfind("tcp://127.0.0.1:", 0), 0u) << line;
  EXPECT_EQ(ep["laser"].get<std::string>().rfind("serial:///dev/pts/", 0), 0u) << line;
  EXPECT_EQ(ep["encoder"].get<std::string>().rfind("canudp://127.0.0.1:", 0), 0u) << line;

  drivers::FunctionGeneratorConfig fc;
  std::vector<drivers::CalibrationPoint> cal;
  for (const auto& row : j["shaker_calibration_mm_per_vpp"]) cal.push_back({row[0].get<double>(), row[1].get<double>()});
  fc.calibration = drivers::CalibrationTable(cal);
  drivers::FunctionGenerator fg(fc, std::make_unique<drivers::LineLink>(drivers::make_tcp_stream(ep["shaker"])));
  auto o = fg.init();
  EXPECT_TRUE(o.ok()) << o.message;
  EXPECT_TRUE(fg.safe_off().ok());

  hal::MonotonicClock clock;
  drivers::OptoNcdtConfig lc;
  lc.measuring_range_mm = j["laser"]["measuring_range_mm"].get<double>();
  std::string laser = ep["laser"].get<std::string>().substr(9);  // strip serial://
  drivers::OptoNcdtLaser l(lc, std::make_unique<drivers::SerialStream>(laser, 115200), clock);
  EXPECT_TRUE(l.init().ok()) << l.last_error();
  EXPECT_TRUE(l.safe_off().ok());

  drivers::CanEncoderConfig ec;
  drivers::CanEncoder e(ec, drivers::make_can_transport(ep["encoder"]), clock);
  EXPECT_TRUE(e.init().ok()) << e.last_error();
  EXPECT_TRUE(e.safe_off().ok());
  EXPECT_EQ(::pclose(p), 0);  // exits cleanly after --duration
}
