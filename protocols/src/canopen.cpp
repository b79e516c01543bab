#include "rheovane/protocols/canopen.hpp"

#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace rheovane::protocols::canopen {

namespace {
constexpr std::uint32_t eff_flag = 0x80000000u, rtr_flag = 0x40000000u, err_flag = 0x20000000u;

CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) f.data[i++] = b;
  return f;
}

void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[3]} << 24);
}

CanFrame sdo_frame(std::uint32_t id, std::uint8_t cs, ObjectAddress a, std::uint32_t value) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data[0] = cs;
  f.data[1] = static_cast<std::uint8_t>(a.index & 0xFF);
  f.data[2] = static_cast<std::uint8_t>(a.index >> 8);
  f.data[3] = a.sub;
  put_u32(&f.data[4], value);
  return f;
}

ObjectAddress address_of(const CanFrame& f) {
  return {static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8)), f.data[3]};
}

std::uint32_t masked(std::uint32_t v, std::uint8_t size) {
  return size >= 4 ? v : v & ((std::uint32_t{1} << (8 * size)) - 1);
}
}  // namespace

std::array<std::uint8_t, wire_size> to_wire(const CanFrame& f) {
  std::array<std::uint8_t, wire_size> out{};
  std::uint32_t id = (f.id & 0x7FF) | (f.rtr ? rtr_flag : 0);
  std::memcpy(out.data(), &id, 4);  // host order, as the kernel's struct
  out[4] = f.dlc;
  std::memcpy(out.data() + 8, f.data.data(), 8);
  return out;
}

std::optional<CanFrame> from_wire(std::span<const std::uint8_t> bytes) {
  if (bytes.size() != wire_size) return std::nullopt;
  std::uint32_t id = 0;
  std::memcpy(&id, bytes.data(), 4);
  if ((id & (eff_flag | err_flag)) || bytes[4] > 8) return std::nullopt;
  CanFrame f;
  f.id = id & 0x7FF;
  f.rtr = (id & rtr_flag) != 0;
  f.dlc = bytes[4];
  std::memcpy(f.data.data(), bytes.data() + 8, 8);
  for (std::size_t i = f.dlc; i < 8; ++i) f.data[i] = 0;  // bytes past len carry no meaning
  return f;
}

std::string to_string(NmtState s) {
  switch (s) {
    case NmtState::boot_up: return "boot-up";
    case NmtState::stopped: return "stopped";
    case NmtState::operational: return "operational";
    case NmtState::pre_operational: return "pre-operational";
  }
  return "state 0x" + std::to_string(static_cast<int>(s));
}

CanFrame make_nmt(NmtCommand c, std::uint8_t node) { return frame(cob::nmt, {static_cast<std::uint8_t>(c), node}); }

std::optional<Nmt> parse_nmt(const CanFrame& f) {
  if (f.id != cob::nmt || f.dlc != 2 || f.rtr) return std::nullopt;
  switch (f.data[0]) {
    case 0x01: case 0x02: case 0x80: case 0x81: case 0x82:
      return Nmt{static_cast<NmtCommand>(f.data[0]), f.data[1]};
    default: return std::nullopt;
  }
}

CanFrame make_heartbeat(std::uint8_t node, NmtState s) {
  return frame(cob::heartbeat + node, {static_cast<std::uint8_t>(s)});
}

std::optional<NmtState> parse_heartbeat(const CanFrame& f, std::uint8_t node) {
  if (f.id != cob::heartbeat + node || f.dlc != 1 || f.rtr) return std::nullopt;
  std::uint8_t s = f.data[0] & 0x7F;  // bit 7 is the (legacy) toggle bit
  switch (s) {
    case 0x00: case 0x04: case 0x05: case 0x7F: return static_cast<NmtState>(s);
    default: return std::nullopt;
  }
}

CanFrame make_sync(std::optional<std::uint8_t> counter) {
  return counter ? frame(cob::sync, {*counter}) : frame(cob::sync, {});
}
bool is_sync(const CanFrame& f) { return f.id == cob::sync && f.dlc <= 1 && !f.rtr; }

CanFrame make_emcy(std::uint8_t node, const Emcy& e) {
  CanFrame f = frame(cob::emcy + node, {static_cast<std::uint8_t>(e.code & 0xFF), static_cast<std::uint8_t>(e.code >> 8),
                                        e.error_register, e.vendor[0], e.vendor[1], e.vendor[2], e.vendor[3], e.vendor[4]});
  return f;
}

std::optional<Emcy> parse_emcy(const CanFrame& f, std::uint8_t node) {
  if (node == 0 || f.id != cob::emcy + node || f.dlc != 8 || f.rtr) return std::nullopt;
  Emcy e;
  e.code = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
  e.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) e.vendor[static_cast<std::size_t>(i)] = f.data[static_cast<std::size_t>(3 + i)];
  return e;
}

std::string describe_abort(std::uint32_t code) {
  switch (code) {
    case sdo_abort::toggle: return "toggle bit not alternated";
    case sdo_abort::timeout: return "SDO protocol timed out";
    case sdo_abort::unknown_command: return "command specifier not valid or unknown";
    case sdo_abort::unsupported_access: return "unsupported access to an object";
    case sdo_abort::write_only: return "attempt to read a write-only object";
    case sdo_abort::read_only: return "attempt to write a read-only object";
    case sdo_abort::no_object: return "object does not exist in the object dictionary";
    case sdo_abort::not_mappable: return "object cannot be mapped to the PDO";
    case sdo_abort::length_mismatch: return "data type does not match, length of service parameter does not match";
    case sdo_abort::no_subindex: return "sub-index does not exist";
    case sdo_abort::value_out_of_range: return "value range of parameter exceeded";
    case sdo_abort::general: return "general error";
    case sdo_abort::wrong_state: return "data cannot be transferred because of the present device state";
    default: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "abort code 0x%08X", code);
      return buf;
    }
  }
}

CanFrame make_sdo_upload_request(std::uint8_t node, ObjectAddress a) { return sdo_frame(cob::sdo_rx + node, 0x40, a, 0); }

CanFrame make_sdo_download_request(std::uint8_t node, ObjectAddress a, std::uint32_t value, std::uint8_t size) {
  std::uint8_t cs = 0;
  switch (size) {
    case 1: cs = 0x2F; break;
    case 2: cs = 0x2B; break;
    case 3: cs = 0x27; break;
    case 4: cs = 0x23; break;
    default: throw std::invalid_argument("SDO expedited download carries 1..4 bytes");
  }
  return sdo_frame(cob::sdo_rx + node, cs, a, masked(value, size));
}

std::optional<SdoResponse> parse_sdo_response(const CanFrame& f, std::uint8_t node) {
  if (f.id != cob::sdo_tx + node || f.dlc != 8 || f.rtr) return std::nullopt;
  SdoResponse r;
  r.address = address_of(f);
  std::uint8_t cs = f.data[0];
  std::uint32_t v = get_u32(&f.data[4]);
  if (cs == 0x80) {
    r.kind = SdoResponse::Kind::abort;
    r.value = v;
  } else if (cs == 0x60) {
    r.kind = SdoResponse::Kind::download_ack;
  } else if ((cs & 0xE0) == 0x40 && (cs & 0x02)) {  // upload response, expedited
    r.kind = SdoResponse::Kind::upload;
    r.size = (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 4;
    r.value = masked(v, r.size);
  } else {
    r.kind = SdoResponse::Kind::unsupported;  // segmented or block transfer: not used here
  }
  return r;
}

std::optional<SdoRequest> parse_sdo_request(const CanFrame& f, std::uint8_t node) {
  if (f.id != cob::sdo_rx + node || f.dlc != 8 || f.rtr) return std::nullopt;
  SdoRequest r;
  r.address = address_of(f);
  std::uint8_t cs = f.data[0];
  std::uint32_t v = get_u32(&f.data[4]);
  if (cs == 0x40) {
    r.kind = SdoRequest::Kind::upload;
  } else if (cs == 0x80) {
    r.kind = SdoRequest::Kind::abort;
    r.value = v;
  } else if ((cs & 0xE0) == 0x20 && (cs & 0x02)) {
    r.kind = SdoRequest::Kind::download;
    r.size = (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 4;
    r.value = masked(v, r.size);
  } else {
    r.kind = SdoRequest::Kind::unsupported;
  }
  return r;
}

CanFrame make_sdo_upload_response(std::uint8_t node, ObjectAddress a, std::uint32_t value, std::uint8_t size) {
  std::uint8_t cs = 0;
  switch (size) {
    case 1: cs = 0x4F; break;
    case 2: cs = 0x4B; break;
    case 3: cs = 0x47; break;
    case 4: cs = 0x43; break;
    default: throw std::invalid_argument("SDO expedited upload carries 1..4 bytes");
  }
  return sdo_frame(cob::sdo_tx + node, cs, a, masked(value, size));
}

CanFrame make_sdo_download_response(std::uint8_t node, ObjectAddress a) { return sdo_frame(cob::sdo_tx + node, 0x60, a, 0); }

CanFrame make_sdo_abort(std::uint8_t node, ObjectAddress a, std::uint32_t code, bool from_server) {
  return sdo_frame((from_server ? cob::sdo_tx : cob::sdo_rx) + node, 0x80, a, code);
}

CanFrame make_position_tpdo(std::uint8_t node, std::uint32_t position) {
  CanFrame f;
  f.id = cob::tpdo1 + node;
  f.dlc = 4;
  put_u32(f.data.data(), position);
  return f;
}

std::optional<std::uint32_t> parse_position_tpdo(const CanFrame& f, std::uint8_t node) {
  if (f.id != cob::tpdo1 + node || f.dlc < 4 || f.rtr) return std::nullopt;
  return get_u32(f.data.data());
}

std::int64_t PositionUnwrapper::update(std::uint32_t raw) {
  if (!started_) {
    started_ = true;
    last_ = raw;
    total_ = raw;
    return total_;
  }
  auto r = static_cast<std::int64_t>(range_);
  std::int64_t step = (static_cast<std::int64_t>(raw) - static_cast<std::int64_t>(last_)) % r;
  if (step > r / 2) step -= r;
  if (step < -r / 2) step += r;
  last_ = raw;
  total_ += step;
  return total_;
}

}  // namespace rheovane::protocols::canopen
