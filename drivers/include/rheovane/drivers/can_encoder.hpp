#pragma once
// CANopen CiA 406 absolute encoder (the vane angle theta) as a hal::AngleSensor. init() runs
// the setup sequence over SDO (pre-operational, check device type 0x1000, read 0x6000: with
// scaling on 0x6001 units per revolution and 0x6002 range, off the physical 0x6501 and
// 0x6502; heartbeat producer 0x1017, TPDO1 invalid -> map 0x6004 -> type 255 + event timer
// 1800:05 and cyclic timer 0x6200 -> valid, NMT start, then the TPDO1 rate measured and
// refused when far from the configured one); a reader thread turns TPDO1 into unwrapped,
// timestamped angles and supervises the heartbeat: a lost heartbeat gives a flagged sample,
// a clear error and, when the node comes back, the setup again (with backoff).
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "rheovane/drivers/can_transport.hpp"
#include "rheovane/drivers/pdo_gaps.hpp"
#include "rheovane/drivers/sample_ring.hpp"
#include "rheovane/hal/clock.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::drivers {

struct CanEncoderConfig {
  std::string name = "vane encoder (CiA 406)";
  std::uint8_t node = 1;
  std::uint16_t event_timer_ms = 2;    // TPDO1 period: 500 Hz
  std::uint16_t heartbeat_ms = 100;    // producer heartbeat written to 0x1017
  double heartbeat_timeout_factor = 3; // lost after this many periods without one
  double direction = 1.0;              // -1 if the encoder counts the other way
  Millis sdo_timeout{100};
  // The TPDO1 rate measured after start must lie within configured / f .. configured * f.
  double rate_tolerance_factor = 2.0;
  Millis rate_window_min{200};  // measured over 40 periods, at least this long
  Millis backoff_initial{50}, backoff_max{2000};
  std::size_t buffer_capacity = 1 << 15;
};

class CanEncoder final : public hal::AngleSensor {
 public:
  CanEncoder(CanEncoderConfig config, std::unique_ptr<CanTransport> bus, hal::Clock& clock);
  ~CanEncoder() override;

  [[nodiscard]] std::string name() const override { return config_.name; }
  [[nodiscard]] std::string endpoint() const override;
  hal::Outcome init() override;
  // Stops the reader and puts the node in pre-operational (no PDOs); the encoder is passive.
  hal::Outcome safe_off() override;
  hal::ReadResult read(std::span<hal::Sample> out) override;
  [[nodiscard]] double nominal_rate_hz() const override { return 1000.0 / config_.event_timer_ms; }
  [[nodiscard]] double resolution_rad() const override;

  // SDO access (also used by tests and tools), one retry after a timeout. Errors name the
  // object and the abort reason.
  hal::Status sdo_read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value);
  hal::Status sdo_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size);

  struct Stats {
    std::uint64_t pdos = 0, heartbeats = 0, flagged = 0, emcy = 0, setups = 0, lost = 0;
    std::uint64_t missed = 0;  // TPDOs that never came (gaps in the event timer's grid)
  };
  [[nodiscard]] Stats stats() const;
  [[nodiscard]] std::string last_error() const;
  [[nodiscard]] std::uint32_t units_per_revolution() const { return units_; }
  // What the last setup found: which resolution applies and why (0x6000 bit 2), the device
  // type, and the TPDO1 rate measured after start.
  [[nodiscard]] std::string scaling() const;
  [[nodiscard]] std::uint32_t device_type() const;
  [[nodiscard]] double measured_rate_hz() const;

 private:
  hal::Outcome setup();
  struct Resolution {
    std::uint32_t units = 0;
    std::uint64_t wrap = 0;
    std::string note;
  };
  hal::Status read_resolution(Resolution& r);
  hal::Status configure_tpdo();
  hal::Status confirm_operational();
  hal::Status check_rate();
  hal::Status sdo_read_once(std::uint16_t index, std::uint8_t sub, std::uint32_t& value);
  hal::Status sdo_write_once(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size);
  // One expedited SDO request and its response (other frames meanwhile are handled as usual).
  hal::Status sdo_exchange(const protocols::canopen::CanFrame& request, protocols::canopen::ObjectAddress address,
                           protocols::canopen::SdoResponse::Kind expected,
                           const std::string& what, const std::string& timeout_hint, std::uint32_t* value);
  void reader();
  void handle(const protocols::canopen::CanFrame& f, double now);
  void flag(double now, const std::string& why, hal::Status s);
  void set_error(const std::string& e);
  hal::Status send(const protocols::canopen::CanFrame& f, const std::string& what);

  CanEncoderConfig config_;
  std::unique_ptr<CanTransport> bus_;
  hal::Clock& clock_;
  SampleRing ring_;
  protocols::canopen::PositionUnwrapper unwrap_;
  Backoff backoff_;
  std::uint32_t units_ = 0;
  std::atomic<bool> running_{false}, operational_{false}, heartbeat_ok_{false};
  std::atomic<std::uint8_t> link_status_{0};
  std::atomic<bool> needs_setup_{false};
  double last_heartbeat_ = 0.0;
  PdoGapCounter gaps_;  // used by setup() and the reader thread, never both at once
  std::thread thread_;
  mutable std::mutex mutex_;
  std::string last_error_;
  std::string scaling_;
  std::uint32_t device_type_ = 0;
  double measured_rate_hz_ = 0.0;
  Stats stats_;
};

}  // namespace rheovane::drivers
