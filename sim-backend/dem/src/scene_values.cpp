#include "rheovane/dem/scene_values.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "rheovane/keys/toml_keys.hpp"

namespace rheovane::dem {
namespace {

thread_local SceneKeyRecorder* active_recorder = nullptr;

void note_read(std::string_view key) {
  if (active_recorder) active_recorder->note(key);
}

}  // namespace

void note_scene_key(std::string_view key) { note_read(key); }

SceneKeyRecorder::SceneKeyRecorder() : outer_(active_recorder) { active_recorder = this; }
SceneKeyRecorder::~SceneKeyRecorder() { active_recorder = outer_; }

void SceneKeyRecorder::refuse_unread(const toml::table& t, std::span<const std::string_view> tables) const {
  // The walk over the leaves and the suggestions are shared with the daemon's config check.
  const auto unread = keys::unread_keys(t, {tables.begin(), tables.end()}, read_);
  std::string text;
  for (const auto& u : unread) {
    text += (text.empty() ? "'" : ", '") + u.key + "'";
    if (!u.suggestion.empty()) text += " (did you mean '" + u.suggestion + "'?)";
  }
  if (!text.empty()) {
    throw std::invalid_argument("scene key(s) " + text +
                                " not used by this scene: check the spelling and the table (docs/DEM.md lists the keys)");
  }
}

bool scene_has(const toml::table& t, std::string_view key) {
  note_read(key);
  return static_cast<bool>(t.at_path(key));
}

double scene_value(const toml::table& t, std::string_view key, double fallback, double min, double max) {
  note_read(key);
  auto view = t.at_path(key);
  if (!view) return fallback;
  std::optional<double> v = view.value<double>();
  std::ostringstream range;
  range << "[" << min << ", " << max << "]";
  if (!v) throw std::invalid_argument("scene key '" + std::string(key) + "' must be a number in " + range.str());
  if (!std::isfinite(*v) || *v < min || *v > max) {
    std::ostringstream os;
    os << "scene key '" << key << "' = " << *v << " is outside the allowed range " << range.str();
    throw std::invalid_argument(os.str());
  }
  return *v;
}

bool scene_bool(const toml::table& t, std::string_view key, bool fallback) {
  note_read(key);
  auto view = t.at_path(key);
  if (!view) return fallback;
  std::optional<bool> v = view.value<bool>();
  if (!v) throw std::invalid_argument("scene key '" + std::string(key) + "' must be true or false");
  return *v;
}

std::string scene_string(const toml::table& t, std::string_view key, std::string fallback) {
  note_read(key);
  auto view = t.at_path(key);
  if (!view) return fallback;
  std::optional<std::string> v = view.value<std::string>();
  if (!v) throw std::invalid_argument("scene key '" + std::string(key) + "' must be a string");
  return *v;
}

void apply_override(toml::table& t, std::string_view assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos || eq == 0) {
    throw std::invalid_argument("--set expects key=value (e.g. contact.e_g=0.8), got '" + std::string(assignment) + "'");
  }
  const std::string key(assignment.substr(0, eq));
  const std::string value(assignment.substr(eq + 1));
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    parsed = toml::table{{"v", value}};  // a bare word: a string
  }
  toml::table* cur = &t;
  std::size_t start = 0;
  while (true) {
    const auto dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) throw std::invalid_argument("--set key '" + key + "' has an empty part");
    if (dot == std::string::npos) {
      cur->insert_or_assign(part, *parsed.get("v"));
      return;
    }
    toml::node* next = cur->get(part);
    if (!next) {
      cur->insert(part, toml::table{});
      next = cur->get(part);
    }
    if (!next->is_table()) throw std::invalid_argument("--set key '" + key + "': '" + part + "' is not a table");
    cur = next->as_table();
    start = dot + 1;
  }
}

}  // namespace rheovane::dem
