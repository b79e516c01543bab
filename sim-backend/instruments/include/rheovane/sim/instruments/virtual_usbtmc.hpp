#pragma once
// A USBTMC device at its bulk-transfer seam: bulk-OUT transfers in (DEV_DEP_MSG_OUT,
// REQUEST_DEV_DEP_MSG_IN), bulk-IN transfers out (DEV_DEP_MSG_IN with the request's bTag),
// and the INITIATE_CLEAR / CHECK_CLEAR_STATUS and INITIATE_ABORT_BULK_IN class requests, in front of any ScpiDevice.
// A test adapts it to the driver's UsbtmcBulkSeam; no kernel or USB stack is involved.
// It behaves as real devices do where the host can get it wrong: after INITIATE_CLEAR its
// bulk-OUT endpoint stays halted (STALL) until CLEAR_FEATURE(ENDPOINT_HALT), CHECK_CLEAR_STATUS
// stays PENDING (bmClear bit 0) until the host has read the reply still in its bulk-IN FIFO,
// a REQUEST_DEV_DEP_MSG_IN asking for TermChar STALLs unless GET_CAPABILITIES offered it, and
// its DEV_DEP_MSG_IN headers carry non-zero reserved bytes.
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rheovane/protocols/usbtmc.hpp"
#include "rheovane/sim/instruments/scpi_device.hpp"

namespace rheovane::sim::instruments {

struct VirtualUsbtmcOptions {
  std::uint8_t device_capabilities = 0x00;  // GET_CAPABILITIES byte 5; bit 0: TermChar supported
  bool halt_bulk_out_on_clear = true;       // bulk-OUT STALLs after INITIATE_CLEAR until CLEAR_FEATURE
  bool nonzero_reserved_bytes = true;       // DEV_DEP_MSG_IN bytes 9..11 not zeroed
};

class VirtualUsbtmcDevice {
 public:
  explicit VirtualUsbtmcDevice(ScpiDevice& device, VirtualUsbtmcOptions options = {})
      : device_(device), options_(options) {}

  // Returns false (a STALL) for a malformed transfer; the reason is in last_error().
  bool bulk_out(std::span<const std::uint8_t> transfer);
  // The next bulk-IN transfer, or nullopt when the device has nothing to send (the host's
  // transfer would time out).
  std::optional<std::vector<std::uint8_t>> bulk_in(std::size_t max_length);
  // Class request; returns the reply bytes (status first).
  std::vector<std::uint8_t> class_request(std::uint8_t request, std::uint16_t value);
  // Standard request CLEAR_FEATURE(ENDPOINT_HALT) to bulk-OUT: the STALL ends.
  void clear_halt_bulk_out();

  // Fault: the next n bulk-IN attempts send nothing although a response is queued (a late
  // reply: unless the host aborts or clears, it answers the following request).
  void withhold_responses(int n);
  [[nodiscard]] std::string last_error() const;
  [[nodiscard]] int clears() const;
  [[nodiscard]] int aborts() const;
  [[nodiscard]] int halt_clears() const;
  [[nodiscard]] bool bulk_out_halted() const;
  // bmTransferAttributes of the last REQUEST_DEV_DEP_MSG_IN seen (bit 1: TermCharEnabled).
  [[nodiscard]] std::uint8_t last_request_attributes() const;

 private:
  ScpiDevice& device_;
  VirtualUsbtmcOptions options_;
  mutable std::mutex mutex_;
  std::string pending_out_;         // payload of a multi-transfer message so far
  std::deque<std::string> responses_;  // whole response messages, '\n'-terminated
  std::string current_;             // the response being sent, possibly in pieces
  std::optional<protocols::usbtmc::BulkHeader> request_;  // last REQUEST_DEV_DEP_MSG_IN
  std::vector<std::uint8_t> fifo_;  // bulk-IN bytes left over when a clear came
  bool out_halted_ = false;
  std::uint8_t last_request_attributes_ = 0;
  int halt_clears_ = 0;
  int withhold_ = 0;
  int clears_ = 0;
  int aborts_ = 0;
  std::string error_;
};

}  // namespace rheovane::sim::instruments
