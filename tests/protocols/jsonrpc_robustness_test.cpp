// Mutated and random inputs (fixed seeds, bounded counts): whatever arrives, handle() does not
// throw and answers with well-formed JSON-RPC 2.0 responses, or with nothing for notifications.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "jsonrpc_test_support.hpp"

namespace rheovane::jsonrpc::testing {
namespace {

void expect_well_formed_response(const json& r) {
  ASSERT_TRUE(r.is_object()) << r;
  EXPECT_EQ(r.value("jsonrpc", ""), "2.0") << r;
  ASSERT_TRUE(r.contains("id")) << r;
  EXPECT_TRUE(r["id"].is_null() || r["id"].is_string() || r["id"].is_number()) << r;
  EXPECT_NE(r.contains("result"), r.contains("error")) << r;
  if (r.contains("error")) {
    EXPECT_TRUE(r["error"]["code"].is_number_integer()) << r;
    EXPECT_TRUE(r["error"]["message"].is_string()) << r;
  }
}

// Checks one input; returns false when a check failed (to stop after the first bad case).
bool check_input(const Dispatcher& d, const std::string& input) {
  std::optional<std::string> text;
  try {
    text = d.handle(input);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "handle() threw " << e.what() << " for: " << input;
    return false;
  }
  const auto parsed_input = json::parse(input, nullptr, false);
  if (!text) {
    // Only notifications (or batches of them) go unanswered, and only valid JSON can be one.
    EXPECT_FALSE(parsed_input.is_discarded()) << "no reply to invalid JSON: " << input;
    return !::testing::Test::HasFailure();
  }
  const auto response = json::parse(*text, nullptr, false);
  EXPECT_FALSE(response.is_discarded()) << "reply is not JSON: " << *text;
  if (response.is_discarded()) return false;
  if (parsed_input.is_discarded()) {
    EXPECT_EQ(response.value("error", json::object()).value("code", 0), code::parse_error) << input;
  }
  if (response.is_array()) {
    EXPECT_FALSE(response.empty()) << input;
    EXPECT_TRUE(parsed_input.is_array()) << "array reply to a non-batch: " << input;
    for (const auto& r : response) expect_well_formed_response(r);
  } else {
    expect_well_formed_response(response);
  }
  return !::testing::Test::HasFailure();
}

std::string mutate(std::string s, std::mt19937& rng) {
  static const std::string alphabet = R"({}[]",:0123456789.-+eE truefalsn\ abc)";
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits && !s.empty(); ++e) {
    const auto at = rng() % s.size();
    switch (rng() % 4) {
      case 0: s[at] = alphabet[rng() % alphabet.size()]; break;
      case 1: s.insert(at, 1, alphabet[rng() % alphabet.size()]); break;
      case 2: s.erase(at, 1); break;
      default: s.resize(at); break;
    }
  }
  return s;
}

json random_value(std::mt19937& rng, int depth) {
  switch (rng() % (depth > 2 ? 5 : 7)) {
    case 0: return nullptr;
    case 1: return rng() % 2 == 0;
    case 2: return static_cast<int>(rng() % 200) - 100;
    case 3: return std::vector<std::string>{"echo", "2.0", "rpc.discover", "shake", "", "x"}[rng() % 6];
    case 4: return 0.5 * static_cast<double>(rng() % 10);
    case 5: {
      json a = json::array();
      for (auto i = rng() % 4; i > 0; --i) a.push_back(random_value(rng, depth + 1));
      return a;
    }
    default: {
      static const std::vector<std::string> keys{"jsonrpc", "method", "params", "id", "amplitude_mm", "extra"};
      json o = json::object();
      for (auto i = rng() % 5; i > 0; --i) o[keys[rng() % keys.size()]] = random_value(rng, depth + 1);
      return o;
    }
  }
}

TEST(JsonRpcRobustness, MutatedRequestsAlwaysGetWellFormedAnswers) {
  const auto d = make_test_dispatcher();
  const std::vector<std::string> seeds{
      R"({"jsonrpc":"2.0","method":"echo","params":{"a":[1,2,{"b":null}]},"id":1})",
      R"({"jsonrpc":"2.0","method":"shake","params":{"amplitude_mm":0.05},"id":"s"})",
      R"([{"jsonrpc":"2.0","method":"echo","params":[1],"id":1},{"jsonrpc":"2.0","method":"who"}])",
      R"({"jsonrpc":"2.0","method":"rpc.discover","id":null})",
  };
  std::mt19937 rng(20261212);
  for (int i = 0; i < 20000; ++i) {
    if (!check_input(d, mutate(seeds[static_cast<std::size_t>(i) % seeds.size()], rng))) return;
  }
}

TEST(JsonRpcRobustness, RandomJsonValuesAlwaysGetWellFormedAnswers) {
  const auto d = make_test_dispatcher();
  std::mt19937 rng(7410);
  for (int i = 0; i < 20000; ++i) {
    json value = random_value(rng, 0);
    if (rng() % 3 == 0) {  // make many of them plausible requests
      value = json{{"jsonrpc", "2.0"}, {"method", random_value(rng, 3)}, {"params", random_value(rng, 1)}};
      if (rng() % 2 == 0) value["id"] = random_value(rng, 3);
    }
    if (!check_input(d, value.dump())) return;
  }
}

}  // namespace
}  // namespace rheovane::jsonrpc::testing
