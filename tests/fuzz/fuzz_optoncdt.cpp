// Fuzz body: optoNCDT stream decoder (every word it emits is 14-bit), command and reply
// parsers (never longer than what they were fed), GET_INFO text, value conversions.
#include <cmath>
#include <vector>

#include "fuzz_check.hpp"
#include "rheovane/protocols/optoncdt.hpp"

namespace o = rheovane::protocols::optoncdt;

int rheovane::fuzz::optoncdt(const std::uint8_t* data, std::size_t size) {
  std::span<const std::uint8_t> in(data, size);
  o::StreamDecoder d;
  std::vector<std::uint16_t> words;
  d.feed(in, words);
  FUZZ_CHECK(words.size() * 2 <= size);
  for (auto w : words) {
    FUZZ_CHECK(w <= 16383);
    auto b = o::encode_value(w);
    std::vector<std::uint16_t> back;
    o::StreamDecoder d2;
    d2.feed(b, back);
    FUZZ_CHECK(back.size() == 1 && back[0] == w);
    if (!o::is_error(w)) FUZZ_CHECK(*o::mm_to_value(o::value_to_mm(w, 10.0), 10.0) == w);
  }
  o::CommandParser cp;
  o::ReplyParser rp;
  for (auto b : in) {
    if (auto c = cp.feed(b)) FUZZ_CHECK(c->params.size() <= 64);
    if (auto r = rp.feed(b)) FUZZ_CHECK(r->data.size() % 4 == 0 && r->data.size() <= size);
  }
  if (auto mr = o::info_measuring_range_mm(in)) FUZZ_CHECK(*mr > 0);
  return 0;
}
