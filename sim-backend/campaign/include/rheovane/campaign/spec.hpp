#pragma once
// A campaign spec (TOML): one scene, overrides for every point ([set]), keys whose values are crossed
// ([grid], with its seeds), groups of keys set together element by element ([paired]), when a point
// stops ([stop]) and how its start-up transient is found ([transient]). Parsed and checked once, with
// errors that name the file, the line and the key; expanded into points in a fixed order.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace rheovane::campaign {

// What is wrong with a spec, as "FILE:LINE: key 'K': what to do".
class SpecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A scene value from the spec: a number, an integer, a flag or a word, as TOML wrote it.
using Value = std::variant<std::int64_t, double, bool, std::string>;
std::string to_text(const Value& v);  // 0.9, 3, true, "glass": the shortest text that reads back the same

struct Assignment {
  std::string key;  // dotted scene key, e.g. contact.e_g (or drive.f_over_f1)
  Value value;
};

// One grid axis: a key and its values; a paired group is several keys stepping together.
struct Axis {
  std::vector<std::string> keys;           // one key, or the keys of a [paired] group
  std::vector<std::vector<Value>> values;  // values[k][i]: key k's i-th value
  std::size_t size() const { return values.empty() ? 0 : values[0].size(); }
};

struct StopRule {
  double time = 50.0;        // t0 (seconds for rig scenes) with the drive on, at most
  double target_se = 0.0;    // > 0: stop once the observable's standard error is below it
  double min_time = 0.0;     // averaging time after the transient before target_se may stop a point
  double check_every = 0.0;  // how often the stop test runs; 0: every 10 transient blocks
};

// The start-up transient: MSER-5 on block means of the observable's rate (see transient.hpp).
struct TransientRule {
  double block = 1.0;  // t0 (s for rig scenes) per block velocity
  int batch = 5;       // blocks per MSER batch
};

struct CampaignSpec {
  std::filesystem::path spec_path;
  std::filesystem::path scene_path;
  std::string scene_text;
  std::vector<Assignment> set;
  std::vector<Axis> axes;            // in the spec's order: [grid] keys, then [paired] groups
  std::vector<std::int64_t> seeds;   // empty: the scene's own seed
  StopRule stop;
  TransientRule transient;
  std::string x_key;                 // the summary's x axis (default: the frequency key, if any)
};

// One point of the grid: its values (not [set]'s), its seed, and a stable identity.
struct Point {
  std::size_t index = 0;
  std::vector<Assignment> values;
  std::int64_t seed = 0;
  bool seed_given = false;
  std::string identity;  // canonical text of everything that decides the point's result
  std::string id;        // 16 hex digits hashing the identity: the point's file name
  std::string label() const;  // "contact.e_g=0.9 drive.frequency=1.6 seed=1"
};

// A frequency given as a multiple of the scene's f1 = sqrt(g/A)/2pi (set per point after building).
inline constexpr std::string_view kFOverF1 = "drive.f_over_f1";

CampaignSpec parse_spec(const std::string& text, const std::filesystem::path& path);
CampaignSpec load_spec(const std::filesystem::path& path);
std::vector<Point> expand(const CampaignSpec& spec);

}  // namespace rheovane::campaign
