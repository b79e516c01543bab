#pragma once
// Micro-Epsilon optoNCDT ILD1402 laser (Delta Z of the top plate) as a hal::DisplacementSensor.
// init() runs the start-up sequence ("---R": the sensor must run the ILD1402 protocol; data off,
// RS422 output channel, binary, GET_INFO check of the measuring range; SET_SCANRATE, which
// reboots the sensor, only when GET_INFO reports another rate, then the end of the boot text is
// awaited; data on); a reader thread decodes the stream, stamps each value
// on the rig clock and queues it. Range errors (16370..) become flagged samples; a stalled or
// lost line yields a flagged sample, a clear error, and a restart with backoff.
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "rheovane/drivers/byte_stream.hpp"
#include "rheovane/drivers/sample_ring.hpp"
#include "rheovane/hal/clock.hpp"
#include "rheovane/hal/instruments.hpp"
#include "rheovane/protocols/optoncdt.hpp"

namespace rheovane::drivers {

struct OptoNcdtConfig {
  std::string name = "laser (optoNCDT ILD1402)";
  double measuring_range_mm = 10.0;
  double reference_mm = 5.0;  // reading (from SMR) at Delta Z = 0
  double sign = -1.0;         // Delta Z = sign * (x - reference): sensor above the plate
  double scan_rate_hz = 1500.0;
  bool check_info = true;      // GET_INFO's "MR:" must equal measuring_range_mm
  Millis command_timeout{300};
  Millis boot_timeout{2000};  // SET_SCANRATE's reply to the boot text's "CI140x"
  Millis boot_quiet{50};      // after "CI140x": no byte this long ends the boot text [U]
  Millis stall_timeout{200};  // no byte for this long while streaming: the line is lost
  Millis backoff_initial{50}, backoff_max{2000};
  std::size_t buffer_capacity = 1 << 16;
};

class OptoNcdtLaser final : public hal::DisplacementSensor {
 public:
  OptoNcdtLaser(OptoNcdtConfig config, std::unique_ptr<ByteStream> stream, hal::Clock& clock);
  ~OptoNcdtLaser() override;

  [[nodiscard]] std::string name() const override { return config_.name; }
  [[nodiscard]] std::string endpoint() const override { return endpoint_; }
  hal::Outcome init() override;
  // Stops the stream (DAT_OUT_OFF) and the reader; the laser itself is eye-safe class 2.
  hal::Outcome safe_off() override;
  hal::ReadResult read(std::span<hal::Sample> out) override;
  [[nodiscard]] double nominal_rate_hz() const override { return config_.scan_rate_hz; }
  [[nodiscard]] double resolution_m() const override;

  struct Stats {
    std::uint64_t values = 0, flagged = 0, resyncs = 0, stalls = 0, restarts = 0, lost = 0;
  };
  [[nodiscard]] Stats stats() const;
  [[nodiscard]] std::string last_error() const;

 private:
  hal::Outcome startup();
  hal::Outcome exchange(std::uint16_t command, std::vector<std::uint32_t> params,
                        protocols::optoncdt::Reply* reply = nullptr);
  hal::Outcome detect_protocol();
  hal::Outcome await_boot();
  hal::Outcome read_info(double& scan_rate_hz);
  hal::Outcome ensure_scan_rate(std::uint32_t code, double reported_hz);
  void reader();
  void decode(std::span<const std::uint8_t> bytes, double t_rx);
  void flag(double t, const std::string& why, hal::Status status);
  void set_error(const std::string& e);
  std::string command_name(std::uint16_t c) const;

  OptoNcdtConfig config_;
  std::unique_ptr<ByteStream> stream_;
  hal::Clock& clock_;
  std::string endpoint_;
  const protocols::optoncdt::DataFormat format_ = protocols::optoncdt::DataFormat::ild1402();
  protocols::optoncdt::StreamDecoder decoder_;
  std::vector<std::uint8_t> pending_;  // stream bytes that followed a reply
  SampleRing ring_;
  StreamStamper stamper_;
  Backoff backoff_;
  std::atomic<bool> running_{false};
  std::atomic<bool> streaming_{false};
  std::atomic<std::uint8_t> link_status_{0};
  std::thread thread_;
  mutable std::mutex mutex_;
  std::string last_error_;
  Stats stats_;
};

}  // namespace rheovane::drivers
