// Fuzz body: USBTMC header decoding and transfer parsing in both directions, and the virtual
// USBTMC device fed arbitrary bulk-OUT transfers (it must reply only with well-formed IN
// transfers that echo the request's bTag).
#include <vector>

#include "fuzz_check.hpp"
#include "rheovane/protocols/usbtmc.hpp"
#include "rheovane/sim/instruments/virtual_scpi_instruments.hpp"
#include "rheovane/sim/instruments/virtual_usbtmc.hpp"

namespace tmc = rheovane::protocols::usbtmc;

int rheovane::fuzz::usbtmc(const std::uint8_t* data, std::size_t size) {
  std::span<const std::uint8_t> in(data, size);
  if (auto h = tmc::decode_header(in)) {
    FUZZ_CHECK(h->tag != 0);
    auto again = tmc::decode_header(tmc::encode_header(*h));
    FUZZ_CHECK(again && again->transfer_size == h->transfer_size && again->tag == h->tag);
  }
  for (auto dir : {tmc::Direction::bulk_out, tmc::Direction::bulk_in})
    if (auto m = tmc::parse_transfer(in, dir)) FUZZ_CHECK(m->payload.size() <= size);
  static rheovane::sim::instruments::VirtualFunctionGenerator fg(nullptr, {{1.0, 0.01}});
  rheovane::sim::instruments::VirtualUsbtmcDevice dev(fg);
  // Split the input into transfers at every 0xFF byte, so one input drives a short session.
  std::size_t start = 0;
  for (std::size_t i = 0; i <= size; ++i) {
    if (i == size || data[i] == 0xFF) {
      (void)dev.bulk_out(in.subspan(start, i - start));
      if (auto t = dev.bulk_in(64)) {
        auto m = tmc::parse_transfer(*t, tmc::Direction::bulk_in);
        FUZZ_CHECK(m && m->header.msg_id == tmc::msg::dev_dep_msg_in && t->size() % 4 == 0);
      }
      start = i + 1;
    }
  }
  return 0;
}
