#pragma once
// Virtual optoNCDT ILD1402 on a pseudo-terminal: answers the binary command frames and "---R",
// and after DAT_OUT_ON streams 2-byte values at the scan rate, made from the rig's Delta Z. As
// the real one, SET_SCANRATE reboots it: silent, then its boot text line by line (with
// "CI1402"), taking no command until the text has ended, and then its data output is back on
// by itself. In the ILD1401 protocol it answers "---R" only and streams 12-bit words at 1000 Hz.
// Fault injection: sensor error codes in place of values, dropped/garbled bytes, a silent
// ("unplugged") sensor.
#include <atomic>
#include <chrono>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "rheovane/protocols/optoncdt.hpp"
#include "rheovane/sim/instruments/faults.hpp"
#include "rheovane/sim/instruments/rig_host.hpp"

namespace rheovane::sim::instruments {

struct VirtualLaserConfig {
  double measuring_range_mm = 10.0;  // ILD1402-10
  double reference_mm = 5.0;         // distance from SMR when Delta Z = 0 (mid-range)
  double sign = -1.0;                // plate up (Delta Z > 0) -> closer to the sensor above it
  std::string model = "ILD1402-10";
  bool ild1401_protocol = false;     // answers ---R with ---14CI1 and uses 12-bit words
  double scan_rate_hz = 1500.0;      // the rate it powers up with (saved in the sensor)
  double boot_time_s = 0.05;         // how long a reboot keeps it silent
  double boot_line_s = 0.005;        // then one line of boot text every this long
};

class VirtualLaser {
 public:
  VirtualLaser(RigHost* rig, VirtualLaserConfig config = {});
  ~VirtualLaser();
  VirtualLaser(const VirtualLaser&) = delete;
  VirtualLaser& operator=(const VirtualLaser&) = delete;

  void start();
  void stop();
  // The slave side, for the driver: "/dev/pts/N".
  [[nodiscard]] const std::string& device_path() const { return slave_path_; }
  [[nodiscard]] std::string address() const { return "serial://" + slave_path_; }
  void set_faults(const LinkFaults& f);

  struct Status {
    bool streaming = false;
    bool rs422 = false;
    bool ascii = false;
    double scan_rate_hz = 1500.0;
    std::uint64_t values_sent = 0;
    int reboots = 0;
  };
  Status status() const;

 private:
  void run();
  // Prints the boot lines that are due; true while the reboot lasts (input is lost meanwhile).
  bool advance_boot(double now);
  void handle(const protocols::optoncdt::CommandFrame& c);
  void stream_due(double now);
  void write_bytes(const std::uint8_t* p, std::size_t n, bool faultable);
  std::uint16_t value_at(double t, RigHost::Pick pick = RigHost::Pick::interpolate);
  double own_now() const;  // the sensor's own time base (seconds since construction)

  RigHost* rig_;
  VirtualLaserConfig config_;
  protocols::optoncdt::DataFormat format_;
  int master_ = -1;
  int slave_keepalive_ = -1;
  std::string slave_path_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  mutable std::mutex mutex_;
  LinkFaults faults_;
  std::mt19937_64 rng_{1};
  Status status_;
  double stream_t0_ = 0.0;
  std::uint64_t stream_sent_ = 0;
  std::uint64_t faulted_bytes_ = 0;
  double booting_until_ = -1.0;  // silent until then, then the boot text
  std::size_t boot_lines_sent_ = 0;
  double next_boot_line_at_ = 0.0;
  std::chrono::steady_clock::time_point origin_ = std::chrono::steady_clock::now();
};

}  // namespace rheovane::sim::instruments
