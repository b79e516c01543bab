#pragma once
// Shared by the fuzz bodies: an invariant check that aborts (libFuzzer reports the input; the
// gtest replay fails), and the body signature used both by libFuzzer entry points and by the
// corpus-replay test.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(cond)                                                           \
  do {                                                                             \
    if (!(cond)) {                                                                 \
      std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                \
    }                                                                              \
  } while (0)

namespace rheovane::fuzz {
int scpi(const std::uint8_t* data, std::size_t size);
int optoncdt(const std::uint8_t* data, std::size_t size);
int canopen(const std::uint8_t* data, std::size_t size);
int usbtmc(const std::uint8_t* data, std::size_t size);
// HTTP request bytes through the daemon's router, dispatcher and handlers (fuzz_rpc_entry.cpp).
int rpc_entry(const std::uint8_t* data, std::size_t size);
}  // namespace rheovane::fuzz
