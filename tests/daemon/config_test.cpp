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

TEST(Config, RpcAndPlanLimitsAreReadFromTheirTables) {
  const DaemonConfig c = parse_config(
      "[server]\nrpc_max_depth = 16\nrpc_max_batch = 50\nrpc_max_reply_bytes = 65536\n"
      "[limits]\nmax_points = 300\nmax_run_hours = 2.5\nmax_repeats = 4\n",
      "t.toml");
  EXPECT_EQ(c.rpc.max_depth, 16u);
  EXPECT_EQ(c.rpc.max_batch, 50u);
  EXPECT_EQ(c.rpc.max_reply_bytes, 65536u);
  EXPECT_EQ(c.limits.max_points, 300u);
  EXPECT_DOUBLE_EQ(c.limits.max_run_hours, 2.5);
  EXPECT_EQ(c.limits.max_repeats, 4);
  const DaemonConfig d = parse_config("", "t.toml");
  EXPECT_EQ(d.rpc.max_depth, 64u);
  EXPECT_EQ(d.limits.max_points, 2000u);
  EXPECT_DOUBLE_EQ(d.limits.max_run_hours, 24.0);
}

TEST(Config, CountsMustBeWholeNumbersInRange) {
  for (const char* bad : {"[server]\nrpc_max_depth = 2\n", "[server]\nrpc_max_batch = 1.5\n", "[limits]\nmax_points = 0\n"}) {
    EXPECT_THROW(parse_config(bad, "t.toml"), ConfigError) << bad;
  }
}

TEST(Config, TablesOfOtherReadersAreAcceptedOnceDeclared) {
  // [rig] is checked by the drivers when a hardware rig is built, so any key passes here.
  EXPECT_NO_THROW(parse_config("[rig]\nshaker = \"tcp://10.0.0.2:5025\"\n", "t.toml"));
  EXPECT_THROW(parse_config("[guard]\nheartbeat_s = 1\n", "t.toml"), ConfigError);
  declare_config_keys("guard", {"heartbeat_s"});
  declare_config_keys("server", {"motd"});  // an addition to a table this file reads
  EXPECT_NO_THROW(parse_config("[guard]\nheartbeat_s = 1\n[server]\nmotd = \"hello\"\n", "t.toml"));
  EXPECT_THROW(parse_config("[guard]\nheartbeat = 1\n", "t.toml"), ConfigError);
}
