#pragma once
// FNV-1a, 64 bits: names a point's files after everything that decides its result, so that a
// changed spec never reuses a stale result and an unchanged point is never run twice.
#include <cstdint>
#include <string_view>

namespace rheovane::campaign {

inline std::uint64_t fnv1a64(std::string_view s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace rheovane::campaign
