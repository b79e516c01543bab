#pragma once
// CANopen CiA 406 absolute encoder (the vane angle theta) as a hal::AngleSensor. init() runs
// the setup sequence over SDO (pre-operational, check device type 0x1000, read 0x6001 units
// per revolution and 0x6002 range, heartbeat producer 0x1017, TPDO1 invalid -> map 0x6004 ->
// type 254 + event timer -> valid, NMT start); a reader thread turns TPDO1 into unwrapped,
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

 private:
  hal::Outcome setup();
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
  Stats stats_;
};

}  // namespace rheovane::drivers
