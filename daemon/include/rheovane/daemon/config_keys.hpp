#pragma once
// The start-up check of rheovaned's config file: every table and key the daemon reads, so that a
// key or table nothing reads (max_frequncy_hz, [limts]) stops the daemon with file, line and the
// close match. Apart from config.hpp because it needs toml++, which most users of the config don't.
#include <string>

#include <toml++/toml.h>

#include "rheovane/daemon/config.hpp"
#include "rheovane/keys/toml_keys.hpp"

namespace rheovane::daemon {

// Every table and key rheovaned reads: its own ([server], [storage], [log], [limits], [sweep]),
// [acquisition], [rig] (checked by the drivers), and whatever declare_config_keys() added.
keys::KnownKeys known_config_keys();

// Throws ConfigError listing each key or table of `root` that known_config_keys() lacks.
void refuse_unknown_config_keys(const toml::table& root, const std::string& origin);

// The [acquisition] keys, declared by acq_config.cpp next to their reader.
void declare_acquisition_config_keys(keys::KnownKeys& known);

}  // namespace rheovane::daemon
