// Fuzz body: 16-byte can_frame decoding and every CANopen parser on the result; a decoded
// frame re-encodes to the canonical form; the unwrapper never jumps by more than half a range.
#include <vector>

#include "fuzz_check.hpp"
#include "rheovane/protocols/canopen.hpp"

namespace co = rheovane::protocols::canopen;

int rheovane::fuzz::canopen(const std::uint8_t* data, std::size_t size) {
  std::span<const std::uint8_t> in(data, size);
  co::PositionUnwrapper unwrap(std::uint64_t{1} << 25);
  std::int64_t last = 0;
  bool started = false;
  for (std::size_t off = 0; off + co::wire_size <= size; off += co::wire_size) {
    auto f = co::from_wire(in.subspan(off, co::wire_size));
    if (!f) continue;
    FUZZ_CHECK(f->dlc <= 8 && f->id <= 0x7FF);
    auto again = co::from_wire(co::to_wire(*f));
    FUZZ_CHECK(again && *again == *f);
    for (std::uint8_t node : {std::uint8_t{1}, static_cast<std::uint8_t>(f->id & 0x7F)}) {
      (void)co::parse_nmt(*f);
      (void)co::parse_heartbeat(*f, node);
      (void)co::parse_emcy(*f, node);
      if (auto r = co::parse_sdo_response(*f, node); r && r->kind == co::SdoResponse::Kind::upload)
        FUZZ_CHECK(r->size >= 1 && r->size <= 4);
      if (auto q = co::parse_sdo_request(*f, node); q && q->kind == co::SdoRequest::Kind::download)
        FUZZ_CHECK(q->size >= 1 && q->size <= 4);
      if (auto p = co::parse_position_tpdo(*f, node)) {
        std::int64_t now = unwrap.update(*p % (1u << 25));
        if (started) FUZZ_CHECK(now - last <= (1 << 24) && last - now <= (1 << 24));
        last = now;
        started = true;
      }
    }
  }
  return 0;
}
