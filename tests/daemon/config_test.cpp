#include <gtest/gtest.h>

#include "rheovane/daemon/config.hpp"

using namespace rheovane::daemon;

TEST(Config, ShippedFileParsesToTheDefaults) {
  const DaemonConfig c = load_config(std::string(RHEOVANE_SOURCE_DIR) + "/config/rheovaned.toml");
  EXPECT_EQ(c.server.address, "127.0.0.1");
  EXPECT_EQ(c.server.port, 7410);
  EXPECT_DOUBLE_EQ(c.limits.max_amplitude_m, 0.1e-3);
  EXPECT_DOUBLE_EQ(c.sweep.motor_voltage_v, 3.0);
}

TEST(Config, DefaultsBindLoopback) { EXPECT_EQ(DaemonConfig{}.server.address, "127.0.0.1"); }

TEST(Config, BadValueNamesKey) {
  try {
    parse_config("[server]\nport = 99999\n", "t.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("server.port"), std::string::npos);
  }
  EXPECT_THROW(parse_config("[server\n", "t.toml"), ConfigError);
  EXPECT_THROW(load_config("/nonexistent/rheovaned.toml"), ConfigError);
}
