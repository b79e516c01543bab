#pragma once
// Typed, range-checked lookups in a DEM scene table (dotted keys), with errors that name the key and
// the allowed range; and --set overrides (key=value, the value parsed as TOML). rheovane_dem cannot
// use rheovane_sim's helpers (sim links dem), so these are its own.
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

}  // namespace rheovane::dem
