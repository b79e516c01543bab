#pragma once
// SCPI over USBTMC. The bulk-transfer seam (UsbtmcBulkSeam) is what libusb provides on
// hardware (LibusbBulkSeam: find by VID:PID, detach the usbtmc kernel driver, claim the
// interface, bulk OUT/IN, INITIATE_CLEAR) and what a virtual device provides in tests.
// UsbtmcLink frames SCPI messages as DEV_DEP_MSG_OUT / REQUEST_DEV_DEP_MSG_IN transfers.
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "rheovane/drivers/scpi_session.hpp"
#include "rheovane/protocols/usbtmc.hpp"

namespace rheovane::drivers {

class UsbtmcBulkSeam {
 public:
  virtual ~UsbtmcBulkSeam() = default;
  virtual hal::Outcome open() = 0;
  virtual void close() = 0;
  [[nodiscard]] virtual bool is_open() const = 0;
  virtual hal::Status bulk_out(std::span<const std::uint8_t> bytes, Millis timeout) = 0;
  // One bulk-IN transfer into buffer; n = bytes received.
  virtual hal::Status bulk_in(std::span<std::uint8_t> buffer, std::size_t& n, Millis timeout) = 0;
  // USBTMC class request to the interface (device-to-host); n = bytes of the reply.
  virtual hal::Status class_request(std::uint8_t request, std::uint16_t value, std::span<std::uint8_t> reply,
                                    std::size_t& n, Millis timeout) = 0;
  // CLEAR_FEATURE(ENDPOINT_HALT) to the bulk-OUT endpoint: ends a STALL and resets the data
  // toggle; the last step of a clear and of a bulk-OUT abort.
  virtual hal::Status clear_halt_bulk_out(Millis timeout) = 0;
  [[nodiscard]] virtual std::string endpoint() const = 0;
  [[nodiscard]] virtual std::string last_error() const = 0;
};

// libusb-1.0 implementation. vid:pid as in the VISA string USB0::0x0957::0x2807::SERIAL::INSTR.
class LibusbBulkSeam final : public UsbtmcBulkSeam {
 public:
  LibusbBulkSeam(std::uint16_t vid, std::uint16_t pid, std::string serial = {});
  ~LibusbBulkSeam() override;
  hal::Outcome open() override;
  void close() override;
  [[nodiscard]] bool is_open() const override { return handle_ != nullptr; }
  hal::Status bulk_out(std::span<const std::uint8_t> bytes, Millis timeout) override;
  hal::Status bulk_in(std::span<std::uint8_t> buffer, std::size_t& n, Millis timeout) override;
  hal::Status class_request(std::uint8_t request, std::uint16_t value, std::span<std::uint8_t> reply, std::size_t& n,
                            Millis timeout) override;
  hal::Status clear_halt_bulk_out(Millis timeout) override;
  [[nodiscard]] std::string endpoint() const override;
  [[nodiscard]] std::string last_error() const override { return error_; }

 private:
  std::uint16_t vid_, pid_;
  std::string serial_;
  void* context_ = nullptr;  // libusb_context*, kept opaque so this header needs no libusb.h
  void* handle_ = nullptr;   // libusb_device_handle*
  int interface_ = -1;
  std::uint8_t ep_out_ = 0, ep_in_ = 0;
  bool reattach_ = false;
  std::string error_;
};

class UsbtmcLink final : public ScpiLink {
 public:
  explicit UsbtmcLink(std::unique_ptr<UsbtmcBulkSeam> seam, std::uint32_t max_transfer = 4096)
      : seam_(std::move(seam)), max_transfer_(max_transfer) {}
  hal::Outcome connect(Deadline deadline) override;
  void disconnect() override { seam_->close(); }
  [[nodiscard]] bool connected() const override { return seam_->is_open(); }
  hal::Status send(const std::string& message, Deadline deadline) override;
  hal::Status receive(std::string& message, Deadline deadline) override;
  // The clear of the Linux usbtmc driver (usbtmc_ioctl_clear), when one is due (after a
  // (re)connect or a failure): INITIATE_CLEAR, CHECK_CLEAR_STATUS until SUCCESS, reading
  // bulk-IN while the device says it still holds data (bmClear bit 0), then
  // CLEAR_FEATURE(ENDPOINT_HALT) on bulk-OUT. A clear that fails is retried before the next
  // exchange; its reason is in last_error().
  void flush_input() override;
  // One clear now (flush_input does it only when due).
  hal::Status clear();
  [[nodiscard]] std::string endpoint() const override { return seam_->endpoint(); }
  [[nodiscard]] std::string last_error() const override { return error_.empty() ? seam_->last_error() : error_; }
  // GET_CAPABILITIES as read on connect; nullopt when the device refused it (then no TermChar).
  [[nodiscard]] const std::optional<protocols::usbtmc::Capabilities>& capabilities() const { return capabilities_; }
  // TermCharEnabled goes out in REQUEST_DEV_DEP_MSG_IN only when the device says it supports it.
  [[nodiscard]] bool uses_term_char() const { return capabilities_ && capabilities_->term_char(); }

 private:
  std::unique_ptr<UsbtmcBulkSeam> seam_;
  std::uint32_t max_transfer_;
  protocols::usbtmc::TagSequencer tags_;
  // INITIATE_ABORT_BULK_IN/OUT for the transfer with bTag `tag`, then CHECK_*_STATUS until
  // it is no longer PENDING (bulk-IN: reading what the device still holds; bulk-OUT: then
  // CLEAR_FEATURE(ENDPOINT_HALT)). Falls back to a clear when the device refuses.
  void abort_transfer(bool bulk_in, std::uint8_t tag);
  // Polls a CHECK_*_STATUS request until SUCCESS, draining bulk-IN while bit 0 of byte 1 says so.
  hal::Status poll_status(std::uint8_t check_request, const char* what);
  void drain_bulk_in();
  void read_capabilities();

  std::optional<protocols::usbtmc::Capabilities> capabilities_;

  std::string error_;
  bool needs_clear_ = false;
};

}  // namespace rheovane::drivers
