// A third-party client (Debian's python3-pyvisa-py, TCPIP SOCKET resources) against the virtual
// SCPI instruments: proves the dialect is the instruments' own, not one shared with our driver.
// Skipped, saying why, where /usr/bin/python3 has no pyvisa (scripts/install-deps.sh installs it).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "virtual_scpi_bench.hpp"

namespace {

int run(const std::string& cmd, std::string& output) {
  output.clear();
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) output += buf;
  return ::pclose(p);
}

TEST(PyvisaClient, TalksToTheVirtualInstrumentsAsToRealOnes) {
  std::string out;
  if (run("timeout 20 /usr/bin/python3 -c 'import pyvisa, pyvisa_py'", out) != 0)
    GTEST_SKIP() << "python3-pyvisa-py not installed: " << out;
  rheovane::testing::VirtualScpiBench bench;
  std::string cmd = "timeout 30 /usr/bin/python3 " RHEOVANE_SOURCE_DIR "/tests/drivers/pyvisa_client.py " +
                    std::to_string(bench.fg_server->port()) + " " + std::to_string(bench.psu_server->port());
  int rc = run(cmd, out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("answered as the real ones do"), std::string::npos) << out;
  EXPECT_FALSE(bench.rig->shaker_state().output_on);
}

}  // namespace
