#pragma once
// Typed, range-checked lookups in a DEM scene table (dotted keys), with errors that name the key and
// the allowed range; and --set overrides (key=value, the value parsed as TOML). rheovane_dem cannot
// use rheovane_sim's helpers (sim links dem), so these are its own.
#include <array>
#include <set>
#include <span>
#include <string>
#include <string_view>

#include <toml++/toml.h>

namespace rheovane::dem {

double scene_value(const toml::table& t, std::string_view key, double fallback, double min, double max);
bool scene_bool(const toml::table& t, std::string_view key, bool fallback);
std::string scene_string(const toml::table& t, std::string_view key, std::string fallback);
bool scene_has(const toml::table& t, std::string_view key);

// Applies "a.b.c=value": value is read as a TOML value (number, bool, "string"; a bare word is taken
// as a string). Creates missing tables. Throws std::invalid_argument with the reason.
void apply_override(toml::table& t, std::string_view assignment);

// Records `key` as read in the SceneKeyRecorder active on this thread, if any (for other layers'
// lookups, such as the surrogate model's).
void note_scene_key(std::string_view key);

// While alive, records every key the lookups above read on this thread, so that a scene key nothing
// reads (a typo in the file or in --set above all) can be refused instead of silently ignored.
class SceneKeyRecorder {
 public:
  SceneKeyRecorder();
  ~SceneKeyRecorder();
  SceneKeyRecorder(const SceneKeyRecorder&) = delete;
  SceneKeyRecorder& operator=(const SceneKeyRecorder&) = delete;
  void note(std::string_view key) { read_.insert(std::string(key)); }
  // Keys this reader knowingly leaves to another (e.g. the daemon's motor torque in rheovane-sim).
  void accept(std::string_view key) { note(key); }
  // Throws std::invalid_argument naming each key under `tables` that nothing read, with the read key
  // of the same name elsewhere as a suggestion (dem.e_g -> contact.e_g).
  void refuse_unread(const toml::table& t, std::span<const std::string_view> tables) const;

 private:
  std::set<std::string> read_;
  SceneKeyRecorder* outer_;
};

// The tables only the DEM reads (checked by rheovane-sim); the DEM rig also owns [sensors].
inline constexpr std::array<std::string_view, 8> kDemSceneTables = {"dem",     "box",   "rig", "contact",
                                                                    "effects", "drive", "run", "observables"};
inline constexpr std::array<std::string_view, 9> kDemRigSceneTables = {
    "dem", "box", "rig", "contact", "effects", "drive", "run", "observables", "sensors"};

}  // namespace rheovane::dem
