#pragma once
// A sampled signal as parallel arrays: time (s), value, and a validity flag per sample.
#include <cstdint>
#include <vector>

namespace rheovane::analysis {

struct Series {
  std::vector<double> t;
  std::vector<double> v;
  std::vector<std::uint8_t> valid;  // 1 = valid; empty means all valid

  [[nodiscard]] std::size_t size() const { return t.size(); }
  [[nodiscard]] bool is_valid(std::size_t i) const { return valid.empty() || valid[i] != 0; }
};

}  // namespace rheovane::analysis
