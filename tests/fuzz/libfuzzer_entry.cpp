// libFuzzer entry point; RHEOVANE_FUZZ_BODY names the body (rheovane::fuzz::scpi, ...).
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return RHEOVANE_FUZZ_BODY(data, size);
}
