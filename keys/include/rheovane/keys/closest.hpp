#pragma once
// "Did you mean ...?" for a name a user typed (a JSON-RPC parameter, a config key, a table): the
// known name nearest in edit distance, when it is near enough to be a typo. Std only, so the
// protocols layer can use it as well as the config and scene readers.
#include <algorithm>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rheovane::keys {

// Optimal string alignment distance: insertions, deletions, substitutions and swaps of two
// neighbours each cost 1 (a swap is the commonest typing slip: "dwlel" for "dwell").
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::size_t> prev2(m + 1), prev(m + 1), cur(m + 1);
  for (std::size_t j = 0; j <= m; ++j) prev[j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) cur[j] = std::min(cur[j], prev2[j - 2] + 1);
    }
    std::swap(prev2, prev);
    std::swap(prev, cur);
  }
  return prev[m];
}

// Names longer than this are never anyone's typo of a known name; skipping them keeps a hostile
// megabyte-long key from costing megabytes x names of work.
inline constexpr std::size_t kLongestTypo = 64;

// The known name closest to `typed`, if at most about a third of it differs (at least 2 edits
// allowed, so short names get a suggestion too). Ties go to the first in `known`.
template <typename Names>
std::optional<std::string> closest(std::string_view typed, const Names& known) {
  if (typed.empty() || typed.size() > kLongestTypo) return std::nullopt;
  const std::size_t allowed = std::max<std::size_t>(2, typed.size() / 3);
  std::optional<std::string> best;
  std::size_t best_distance = allowed + 1;
  for (const auto& name : known) {
    const std::string_view candidate(name);
    if (candidate.size() > typed.size() + allowed || candidate.size() + allowed < typed.size()) continue;
    const std::size_t d = edit_distance(typed, candidate);
    if (d < best_distance && d < std::max(typed.size(), candidate.size())) {
      best_distance = d;
      best = std::string(candidate);
    }
  }
  return best;
}

// "; did you mean 'dwell_s'?" or "" when nothing is close.
template <typename Names>
std::string did_you_mean(std::string_view typed, const Names& known) {
  const auto match = closest(typed, known);
  return match ? "; did you mean '" + *match + "'?" : std::string();
}

}  // namespace rheovane::keys
