#pragma once
// USBTMC (USB Test & Measurement Class) bulk framing, pure: the 12-byte bulk header (build and
// parse), bTag sequencing, EOM, zero padding to a multiple of 4, REQUEST_DEV_DEP_MSG_IN and the
// DEV_DEP_MSG_IN reply, plus the class-request and status codes. Both the host driver and the
// virtual device at the bulk seam use it. Facts: ../shared/reference/protocols.md section 3.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace rheovane::protocols::usbtmc {

namespace msg {
constexpr std::uint8_t dev_dep_msg_out = 1;
constexpr std::uint8_t request_dev_dep_msg_in = 2;
constexpr std::uint8_t dev_dep_msg_in = 2;
constexpr std::uint8_t vendor_specific_out = 126;
constexpr std::uint8_t request_vendor_specific_in = 127;
constexpr std::uint8_t usb488_trigger = 128;
}  // namespace msg

namespace request {
constexpr std::uint8_t initiate_abort_bulk_out = 1;
constexpr std::uint8_t check_abort_bulk_out_status = 2;
constexpr std::uint8_t initiate_abort_bulk_in = 3;
constexpr std::uint8_t check_abort_bulk_in_status = 4;
constexpr std::uint8_t initiate_clear = 5;
constexpr std::uint8_t check_clear_status = 6;
constexpr std::uint8_t get_capabilities = 7;
constexpr std::uint8_t indicator_pulse = 64;
}  // namespace request

namespace status {
constexpr std::uint8_t success = 0x01;
constexpr std::uint8_t pending = 0x02;
constexpr std::uint8_t failed = 0x80;
constexpr std::uint8_t transfer_not_in_progress = 0x81;
}  // namespace status

constexpr std::size_t header_size = 12;
constexpr std::uint8_t attr_eom = 0x01;             // DEV_DEP_MSG_OUT / _IN: last transfer of a message
constexpr std::uint8_t attr_term_char_enabled = 0x02;  // REQUEST_DEV_DEP_MSG_IN (bit 1) [U: bit position]
constexpr std::uint8_t interface_class = 0xFE, interface_subclass = 0x03;

// GET_CAPABILITIES reply (USBTMC 1.00 section 4.2.1.8, 0x18 bytes): byte 0 status, 2..3
// bcdUSBTMC, 4 interface capabilities, 5 device capabilities (bit 0: the device supports
// TermChar in REQUEST_DEV_DEP_MSG_IN), 14..15 the USB488 subclass's. The Linux usbtmc driver
// reads bytes 4/5 and refuses TermCharEnabled when bit 0 of byte 5 is clear.
constexpr std::size_t capabilities_size = 0x18;
struct Capabilities {
  std::uint16_t bcd_usbtmc = 0;
  std::uint8_t interface_caps = 0;
  std::uint8_t device_caps = 0;
  [[nodiscard]] bool term_char() const { return (device_caps & 0x01) != 0; }
};
// nullopt (with a reason) unless the reply is long enough and its status is SUCCESS.
std::optional<Capabilities> parse_capabilities(std::span<const std::uint8_t> reply, std::string* error = nullptr);
// CHECK_CLEAR_STATUS / CHECK_ABORT_BULK_IN_STATUS: bit 0 of byte 1 (bmClear, bmAbortBulkIn)
// says the device still holds data in its bulk-IN FIFO that the host must read to finish.
constexpr std::uint8_t status_bulk_in_fifo_bit = 0x01;

struct BulkHeader {
  std::uint8_t msg_id = 0;
  std::uint8_t tag = 1;               // 1..255
  std::uint32_t transfer_size = 0;    // payload bytes (OUT, IN) or the most the host accepts (REQUEST)
  std::uint8_t attributes = 0;
  std::uint8_t term_char = 0;
};

std::array<std::uint8_t, header_size> encode_header(const BulkHeader& h);
// Checks bTag and bTagInverse; reserved bytes are ignored (devices do not all zero them).
// error says what was wrong.
std::optional<BulkHeader> decode_header(std::span<const std::uint8_t> bytes, std::string* error = nullptr);

// bTag: 1, 2, ..., 255, 1, ... (0 is not a valid tag).
class TagSequencer {
 public:
  std::uint8_t next() {
    std::uint8_t t = next_;
    next_ = next_ == 255 ? 1 : static_cast<std::uint8_t>(next_ + 1);
    return t;
  }

 private:
  std::uint8_t next_ = 1;
};

// Header + payload + zero padding to a multiple of 4.
std::vector<std::uint8_t> make_dev_dep_msg_out(std::uint8_t tag, std::span<const std::uint8_t> payload, bool eom = true);
std::array<std::uint8_t, header_size> make_request_dev_dep_msg_in(std::uint8_t tag, std::uint32_t max_size,
                                                                  std::optional<std::uint8_t> term_char = std::nullopt);
// Device side reply.
std::vector<std::uint8_t> make_dev_dep_msg_in(std::uint8_t tag, std::span<const std::uint8_t> payload, bool eom = true);

struct Message {
  BulkHeader header;
  std::vector<std::uint8_t> payload;  // transfer_size bytes (padding removed)
  [[nodiscard]] bool eom() const { return (header.attributes & attr_eom) != 0; }
};
// One complete bulk transfer (header + payload [+ padding]); nullopt with a reason otherwise.
// A short transfer (fewer payload bytes than transfer_size) is an error: the caller must
// gather a whole transfer first.
// MsgID 2 means REQUEST_DEV_DEP_MSG_IN on bulk-OUT and DEV_DEP_MSG_IN on bulk-IN: say which.
enum class Direction { bulk_out, bulk_in };
std::optional<Message> parse_transfer(std::span<const std::uint8_t> bytes, Direction direction,
                                      std::string* error = nullptr);

}  // namespace rheovane::protocols::usbtmc
