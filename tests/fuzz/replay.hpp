#pragma once
// Replays a fuzz body over its seed corpus (tests/fuzz/corpus/<body>/) and over seeded random
// mutations of it, so CI exercises each body with g++ and no libFuzzer. A crash or a failed
// invariant aborts the test. RHEOVANE_FUZZ_REPLAY_ITERATIONS overrides the mutation count.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "fuzz_check.hpp"

namespace rheovane::fuzz::replay {

using Body = int (*)(const std::uint8_t*, std::size_t);

inline std::vector<std::vector<std::uint8_t>> corpus(const std::string& name) {
  std::vector<std::vector<std::uint8_t>> out;
  std::filesystem::path dir = std::filesystem::path(RHEOVANE_SOURCE_DIR) / "tests/fuzz/corpus" / name;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    std::ifstream f(e.path(), std::ios::binary);
    out.emplace_back(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  return out;
}

inline void replay(const std::string& name, Body body, int iterations = 50000) {
  auto seeds = corpus(name);
  ASSERT_FALSE(seeds.empty()) << "no seed corpus for " << name;
  for (const auto& s : seeds) body(s.data(), s.size());
  if (const char* n = std::getenv("RHEOVANE_FUZZ_REPLAY_ITERATIONS")) iterations = std::atoi(n);
  std::mt19937_64 rng(12345);
  for (int i = 0; i < iterations; ++i) {
    std::vector<std::uint8_t> x = seeds[rng() % seeds.size()];
    int edits = 1 + static_cast<int>(rng() % 8);
    for (int k = 0; k < edits; ++k) {
      switch (rng() % 4) {
        case 0: if (!x.empty()) x[rng() % x.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8)); break;
        case 1: x.insert(x.begin() + static_cast<std::ptrdiff_t>(x.empty() ? 0 : rng() % x.size()), static_cast<std::uint8_t>(rng())); break;
        case 2: if (!x.empty()) x.erase(x.begin() + static_cast<std::ptrdiff_t>(rng() % x.size())); break;
        case 3: if (!x.empty()) x.resize(rng() % x.size()); break;
      }
    }
    body(x.data(), x.size());
  }
}

}  // namespace rheovane::fuzz::replay
