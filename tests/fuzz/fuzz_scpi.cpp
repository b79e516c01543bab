// Fuzz body: SCPI reply parsers, program parser, header matcher, line framing, and the virtual
// function generator's command handling (the server side of the dialect).
#include <cmath>
#include <string>

#include "fuzz_check.hpp"
#include "rheovane/protocols/scpi.hpp"
#include "rheovane/sim/instruments/virtual_scpi_instruments.hpp"

namespace scpi = rheovane::protocols::scpi;

int rheovane::fuzz::scpi(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  if (auto v = scpi::parse_number(text)) {
    FUZZ_CHECK(std::isfinite(*v) || std::isinf(*v));
    if (std::isfinite(*v)) FUZZ_CHECK(*scpi::parse_number(scpi::format_number(*v)) == *v);  // round trip
  }
  (void)scpi::parse_error(text);
  (void)scpi::parse_idn(text);
  if (auto a = scpi::parse_apply(text)) {
    if (std::isfinite(a->frequency_hz) && std::isfinite(a->amplitude) && std::isfinite(a->offset_v)) {
      auto again = scpi::parse_apply(scpi::format_apply(*a));
      FUZZ_CHECK(again && again->function == a->function);
    }
  }
  if (auto p = scpi::parse_program(text)) {
    for (const auto& c : *p) {
      FUZZ_CHECK(!c.header.empty());
      (void)scpi::header_matches("[SOURce#]:VOLTage[:LEVel][:IMMediate][:AMPLitude]", c.header);
    }
  }
  scpi::LineAssembler lines(64);
  lines.feed(text);
  while (auto l = lines.next_line()) FUZZ_CHECK(l->size() <= 64);
  static rheovane::sim::instruments::VirtualFunctionGenerator fg(nullptr, {{1.0, 0.01}});
  static rheovane::sim::instruments::VirtualDcSupply psu(nullptr);
  (void)fg.handle_line(text);
  (void)psu.handle_line(text);
  auto s = fg.state();
  FUZZ_CHECK(s.frequency_hz > 0 && std::isfinite(s.amplitude));
  return 0;
}
