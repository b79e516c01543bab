#pragma once
// A scene file (TOML) says which model emulates the rig and which effects it simulates.
// Common keys live in [scene] and [material]; each model reads its own table.
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <toml++/toml.h>

namespace rheovane::sim {

class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Material {
  std::string name;          // "steel", "glass", "delrin"
  double grain_mass_kg = 0;  // seed: 0.267 g, 0.0854 g, 0.0462 g
  double grain_diameter_m = 4e-3;
};

struct Scene {
  std::filesystem::path path;
  std::string name;
  std::string model;     // "surrogate", "dem", ...
  double pace = 0.0;     // 0: as fast as possible; 1: real time
  std::uint64_t seed = 1;
  Material material;
  toml::table table;     // the whole file, for model-specific sections
};

// Throws SceneError naming the file, the key and what was expected.
Scene load_scene(const std::filesystem::path& path);
Scene parse_scene(std::string_view toml_text, const std::filesystem::path& origin = "<string>");

// Known materials of the seed; throws SceneError listing the known names.
Material material_by_name(const std::string& name);

// Typed lookups in a scene table with a default and a range check; errors name the key.
double scene_number(const toml::table& t, std::string_view dotted_key, double fallback, double min, double max);
bool scene_flag(const toml::table& t, std::string_view dotted_key, bool fallback);

}  // namespace rheovane::sim
