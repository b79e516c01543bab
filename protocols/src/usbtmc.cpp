#include "rheovane/protocols/usbtmc.hpp"

namespace rheovane::protocols::usbtmc {

namespace {
std::size_t padded(std::size_t n) { return (n + 3) & ~std::size_t{3}; }
void set_error(std::string* e, const char* what) {
  if (e) *e = what;
}
}  // namespace

std::array<std::uint8_t, header_size> encode_header(const BulkHeader& h) {
  std::array<std::uint8_t, header_size> b{};
  b[0] = h.msg_id;
  b[1] = h.tag;
  b[2] = static_cast<std::uint8_t>(~h.tag);
  b[3] = 0;
  for (int i = 0; i < 4; ++i) b[4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(h.transfer_size >> (8 * i));
  b[8] = h.attributes;
  b[9] = h.term_char;
  return b;
}

std::optional<BulkHeader> decode_header(std::span<const std::uint8_t> b, std::string* error) {
  if (b.size() < header_size) return set_error(error, "shorter than the 12-byte bulk header"), std::nullopt;
  if (static_cast<std::uint8_t>(~b[1]) != b[2]) return set_error(error, "bTagInverse does not match bTag"), std::nullopt;
  if (b[1] == 0) return set_error(error, "bTag 0 is not valid"), std::nullopt;
  // Bytes 3, 10 and 11 (and 9 outside REQUEST_DEV_DEP_MSG_IN) are reserved: the class spec
  // asks senders for zero, but real devices send other values there and the Linux driver
  // ignores them, so a receiver must too.
  BulkHeader h;
  h.msg_id = b[0];
  h.tag = b[1];
  h.transfer_size = std::uint32_t{b[4]} | (std::uint32_t{b[5]} << 8) | (std::uint32_t{b[6]} << 16) | (std::uint32_t{b[7]} << 24);
  h.attributes = b[8];
  h.term_char = b[9];
  return h;
}

std::optional<Capabilities> parse_capabilities(std::span<const std::uint8_t> r, std::string* error) {
  if (r.size() < 6) return set_error(error, "GET_CAPABILITIES reply shorter than 6 bytes"), std::nullopt;
  if (r[0] != status::success) return set_error(error, "GET_CAPABILITIES status is not SUCCESS"), std::nullopt;
  Capabilities c;
  c.bcd_usbtmc = static_cast<std::uint16_t>(r[2] | (r[3] << 8));
  c.interface_caps = r[4];
  c.device_caps = r[5];
  return c;
}

static std::vector<std::uint8_t> with_payload(const BulkHeader& h, std::span<const std::uint8_t> payload) {
  auto head = encode_header(h);
  std::vector<std::uint8_t> out(head.begin(), head.end());
  out.insert(out.end(), payload.begin(), payload.end());
  out.resize(header_size + padded(payload.size()), 0);
  return out;
}

std::vector<std::uint8_t> make_dev_dep_msg_out(std::uint8_t tag, std::span<const std::uint8_t> payload, bool eom) {
  return with_payload({msg::dev_dep_msg_out, tag, static_cast<std::uint32_t>(payload.size()),
                       static_cast<std::uint8_t>(eom ? attr_eom : 0), 0},
                      payload);
}

std::array<std::uint8_t, header_size> make_request_dev_dep_msg_in(std::uint8_t tag, std::uint32_t max_size,
                                                                  std::optional<std::uint8_t> term_char) {
  return encode_header({msg::request_dev_dep_msg_in, tag, max_size,
                        static_cast<std::uint8_t>(term_char ? attr_term_char_enabled : 0), term_char.value_or(0)});
}

std::vector<std::uint8_t> make_dev_dep_msg_in(std::uint8_t tag, std::span<const std::uint8_t> payload, bool eom) {
  return with_payload({msg::dev_dep_msg_in, tag, static_cast<std::uint32_t>(payload.size()),
                       static_cast<std::uint8_t>(eom ? attr_eom : 0), 0},
                      payload);
}

std::optional<Message> parse_transfer(std::span<const std::uint8_t> bytes, Direction direction, std::string* error) {
  auto h = decode_header(bytes, error);
  if (!h) return std::nullopt;
  Message m;
  m.header = *h;
  if (direction == Direction::bulk_out) {
    if (h->msg_id == msg::request_dev_dep_msg_in || h->msg_id == msg::request_vendor_specific_in ||
        h->msg_id == msg::usb488_trigger)
      return m;  // header only: transfer_size is the most the host will accept
    if (h->msg_id != msg::dev_dep_msg_out && h->msg_id != msg::vendor_specific_out)
      return set_error(error, "unknown MsgID on bulk-OUT"), std::nullopt;
  } else if (h->msg_id != msg::dev_dep_msg_in && h->msg_id != msg::request_vendor_specific_in) {
    return set_error(error, "unknown MsgID on bulk-IN"), std::nullopt;
  }
  if (bytes.size() - header_size < h->transfer_size)
    return set_error(error, "transfer shorter than its TransferSize"), std::nullopt;
  m.payload.assign(bytes.begin() + header_size, bytes.begin() + static_cast<std::ptrdiff_t>(header_size + h->transfer_size));
  return m;
}

}  // namespace rheovane::protocols::usbtmc
