#include <gtest/gtest.h>

#include "rheovane/daemon/acq_config.hpp"
#include "rheovane/daemon/config.hpp"

using namespace rheovane::daemon;

TEST(AcquisitionConfig, DefaultsWithoutTheTableAndOverridesWithIt) {
  const acq::LoopOptions d = parse_acquisition_options("[server]\nport = 1\n", "t.toml");
  EXPECT_TRUE(d.settle.stationary_test);
  EXPECT_EQ(d.settle.target_stderr_rad_s, 0.0);
  const acq::LoopOptions o = parse_acquisition_options(
      "[acquisition]\nsettle_test = 'fixed'\ntarget_stderr_rad_s = 0.004\nsettle_blocks = 8\ncpus = [1]\nsched_fifo = false\n",
      "t.toml");
  EXPECT_FALSE(o.settle.stationary_test);
  EXPECT_DOUBLE_EQ(o.settle.target_stderr_rad_s, 0.004);
  EXPECT_EQ(o.settle.blocks, 8);
  EXPECT_EQ(o.rt.cpus, std::vector<int>{1});
  EXPECT_FALSE(o.rt.sched_fifo);
}

TEST(AcquisitionConfig, ErrorsNameTheKey) {
  try {
    parse_acquisition_options("[acquisition]\nsettle_test = 'sometimes'\n", "x.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("acquisition.settle_test"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_acquisition_options("[acquisition]\nsettle_blocks = 5\n", "x.toml"), ConfigError);
  EXPECT_THROW(parse_acquisition_options("[acquisition]\npriority = 0\n", "x.toml"), ConfigError);
  EXPECT_THROW(parse_acquisition_options("[acquisition]\ncpus = 'one'\n", "x.toml"), ConfigError);
}
