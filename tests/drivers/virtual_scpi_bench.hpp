#pragma once
// Test bench for the SCPI drivers: either a real instrument named by an environment variable
// (RHEOVANE_FG_ADDRESS / RHEOVANE_PSU_ADDRESS = tcp://HOST:PORT, usbtmc://VID:PID or
// serial://PATH@BAUD), or the virtual instrument
// on loopback driven by a FakeRig. The conformance suites run the same bodies on both.
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>

#include "fake_rig.hpp"
#include "rheovane/drivers/dc_supply.hpp"
#include "rheovane/drivers/function_generator.hpp"
#include "rheovane/drivers/hardware_rig.hpp"
#include "rheovane/drivers/tcp_stream.hpp"
#include "rheovane/sim/instruments/rig_host.hpp"
#include "rheovane/sim/instruments/scpi_tcp_server.hpp"
#include "rheovane/sim/instruments/virtual_scpi_instruments.hpp"

namespace rheovane::testing {

inline std::optional<std::string> real_target(const char* env) {
  const char* v = std::getenv(env);
  if (v && *v) return std::string(v);
  return std::nullopt;
}

inline drivers::CalibrationTable test_calibration() {
  return drivers::CalibrationTable({{10.0, 0.012}, {100.0, 0.010}, {1000.0, 0.006}});
}

inline std::vector<sim::instruments::ShakerGainPoint> test_gain() {
  return {{10.0, 0.012}, {100.0, 0.010}, {1000.0, 0.006}};
}

struct VirtualScpiBench {
  FakeRig* rig = nullptr;  // owned by host
  std::unique_ptr<sim::instruments::RigHost> host;
  std::unique_ptr<sim::instruments::VirtualFunctionGenerator> fg;
  std::unique_ptr<sim::instruments::VirtualDcSupply> psu;
  std::unique_ptr<sim::instruments::ScpiTcpServer> fg_server, psu_server;

  VirtualScpiBench() {
    auto r = std::make_unique<FakeRig>();
    rig = r.get();
    host = std::make_unique<sim::instruments::RigHost>(std::move(r));
    fg = std::make_unique<sim::instruments::VirtualFunctionGenerator>(host.get(), test_gain());
    psu = std::make_unique<sim::instruments::VirtualDcSupply>(host.get());
    fg_server = std::make_unique<sim::instruments::ScpiTcpServer>(*fg);
    psu_server = std::make_unique<sim::instruments::ScpiTcpServer>(*psu);
    host->start();
    fg_server->start();
    psu_server->start();
  }
  ~VirtualScpiBench() {
    fg_server->stop();
    psu_server->stop();
    host->stop();
  }
};

inline drivers::ScpiTiming fast_timing() {
  drivers::ScpiTiming t;
  t.connect_timeout = drivers::Millis(500);
  t.reply_timeout = drivers::Millis(300);
  t.backoff_initial = drivers::Millis(20);
  t.backoff_max = drivers::Millis(200);
  return t;
}

inline std::unique_ptr<drivers::FunctionGenerator> make_fg(const std::string& address,
                                                           drivers::ScpiTiming timing = fast_timing()) {
  drivers::FunctionGeneratorConfig c;
  c.calibration = test_calibration();
  c.timing = timing;
  return std::make_unique<drivers::FunctionGenerator>(c, drivers::make_scpi_link(address));
}

inline std::unique_ptr<drivers::DcSupply> make_psu(const std::string& address,
                                                   drivers::ScpiTiming timing = fast_timing()) {
  drivers::DcSupplyConfig c;
  c.timing = timing;
  return std::make_unique<drivers::DcSupply>(c, drivers::make_scpi_link(address));
}

}  // namespace rheovane::testing
