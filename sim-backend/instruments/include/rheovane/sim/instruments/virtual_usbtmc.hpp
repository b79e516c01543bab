#pragma once
// A USBTMC device at its bulk-transfer seam: bulk-OUT transfers in (DEV_DEP_MSG_OUT,
// REQUEST_DEV_DEP_MSG_IN), bulk-IN transfers out (DEV_DEP_MSG_IN with the request's bTag),
// and the INITIATE_CLEAR / CHECK_CLEAR_STATUS and INITIATE_ABORT_BULK_IN class requests, in front of any ScpiDevice.
// A test adapts it to the driver's UsbtmcBulkSeam; no kernel or USB stack is involved.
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

class VirtualUsbtmcDevice {
 public:
  explicit VirtualUsbtmcDevice(ScpiDevice& device) : device_(device) {}

  // Returns false (a STALL) for a malformed transfer; the reason is in last_error().
  bool bulk_out(std::span<const std::uint8_t> transfer);
  // The next bulk-IN transfer, or nullopt when the device has nothing to send (the host's
  // transfer would time out).
  std::optional<std::vector<std::uint8_t>> bulk_in(std::size_t max_length);
  // Class request; returns the reply bytes (status first).
  std::vector<std::uint8_t> class_request(std::uint8_t request, std::uint16_t value);

  // Fault: the next n bulk-IN attempts send nothing although a response is queued (a late
  // reply: unless the host aborts or clears, it answers the following request).
  void withhold_responses(int n);
  [[nodiscard]] std::string last_error() const;
  [[nodiscard]] int clears() const;
  [[nodiscard]] int aborts() const;

 private:
  ScpiDevice& device_;
  mutable std::mutex mutex_;
  std::string pending_out_;         // payload of a multi-transfer message so far
  std::deque<std::string> responses_;  // whole response messages, '\n'-terminated
  std::string current_;             // the response being sent, possibly in pieces
  std::optional<protocols::usbtmc::BulkHeader> request_;  // last REQUEST_DEV_DEP_MSG_IN
  int withhold_ = 0;
  int clears_ = 0;
  int aborts_ = 0;
  std::string error_;
};

}  // namespace rheovane::sim::instruments
