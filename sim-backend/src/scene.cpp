#include "rheovane/sim/scene.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "rheovane/dem/scene_values.hpp"

namespace rheovane::sim {
namespace {

std::string where(const toml::table& t, std::string_view key) {
  const auto* node = t.at_path(key).node();
  const auto& src = node ? node->source() : t.source();
  std::ostringstream os;
  if (src.path) os << *src.path;
  if (src.begin.line) os << ":" << src.begin.line;
  return os.str();
}

}  // namespace

Material material_by_name(const std::string& name) {
  // Grain masses from the seed (4 mm spheres): steel 0.267 g, glass 0.0854 g, delrin 0.0462 g.
  if (name == "steel") return {"steel", 0.267e-3, 4e-3};
  if (name == "glass") return {"glass", 0.0854e-3, 4e-3};
  if (name == "delrin") return {"delrin", 0.0462e-3, 4e-3};
  throw SceneError("unknown material '" + name + "': use one of steel, glass, delrin");
}

double scene_number(const toml::table& t, std::string_view key, double fallback, double min, double max) {
  dem::note_scene_key(key);
  auto view = t.at_path(key);
  if (!view) return fallback;
  std::optional<double> v = view.value<double>();
  if (!v) {
    throw SceneError(where(t, key) + ": '" + std::string(key) + "' must be a number in [" + std::to_string(min) +
                     ", " + std::to_string(max) + "]");
  }
  if (!std::isfinite(*v) || *v < min || *v > max) {
    throw SceneError(where(t, key) + ": '" + std::string(key) + "' = " + std::to_string(*v) +
                     " is outside the allowed range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return *v;
}

bool scene_flag(const toml::table& t, std::string_view key, bool fallback) {
  dem::note_scene_key(key);
  auto view = t.at_path(key);
  if (!view) return fallback;
  std::optional<bool> v = view.value<bool>();
  if (!v) throw SceneError(where(t, key) + ": '" + std::string(key) + "' must be true or false");
  return *v;
}

Scene parse_scene(std::string_view text, const std::filesystem::path& origin) {
  toml::table table;
  try {
    table = toml::parse(text, origin.string());
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin.string() << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": not a valid TOML scene: " << e.description();
    throw SceneError(os.str());
  }
  Scene s;
  s.path = origin;
  s.name = table["scene"]["name"].value_or(origin.stem().string());
  auto model = table["scene"]["model"].value<std::string>();
  if (!model) {
    throw SceneError(origin.string() + ": missing [scene] model = \"surrogate\" | \"dem\" (which backend emulates the rig)");
  }
  s.model = *model;
  s.pace = scene_number(table, "scene.pace", 0.0, 0.0, 1000.0);
  s.seed = static_cast<std::uint64_t>(scene_number(table, "scene.seed", 1.0, 0.0, 9.0e15));
  s.material = material_by_name(table["material"]["name"].value_or(std::string("steel")));
  s.material.grain_mass_kg = scene_number(table, "material.grain_mass_kg", s.material.grain_mass_kg, 1e-9, 1.0);
  s.table = std::move(table);
  return s;
}

Scene load_scene(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) {
    throw SceneError("cannot open scene file '" + path.string() + "': check the path (scenes live in scenes/)");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_scene(buffer.str(), path);
}

}  // namespace rheovane::sim
