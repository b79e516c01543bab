#pragma once
// Serves a ScpiDevice on a pseudo-terminal, as an RS232 SCPI instrument (DP832 and 33220A
// have serial ports): '\n'-terminated program messages in, responses out. The driver opens the
// slave path with SerialStream, exactly as it would /dev/ttyUSB0.
#include <atomic>
#include <string>
#include <thread>

#include "rheovane/sim/instruments/scpi_device.hpp"

namespace rheovane::sim::instruments {

class ScpiPtyServer {
 public:
  explicit ScpiPtyServer(ScpiDevice& device);  // throws std::runtime_error without ptys
  ~ScpiPtyServer();
  ScpiPtyServer(const ScpiPtyServer&) = delete;
  ScpiPtyServer& operator=(const ScpiPtyServer&) = delete;
  void start();
  void stop();
  [[nodiscard]] const std::string& device_path() const { return slave_path_; }
  // serial://PATH@BAUD, for make_scpi_link().
  [[nodiscard]] std::string address(int baud = 9600) const {
    return "serial://" + slave_path_ + "@" + std::to_string(baud);
  }

 private:
  void run();
  ScpiDevice& device_;
  int master_ = -1, slave_keepalive_ = -1;
  std::string slave_path_;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace rheovane::sim::instruments
