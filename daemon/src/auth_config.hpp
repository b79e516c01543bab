#pragma once
// The config keys of access control and of the server's limits: [auth] mode, tokens_file,
// audit_file and the [server] limits (rpc_server.hpp's ServerOptions). Called by parse_config.
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "rheovane/daemon/config.hpp"

namespace rheovane::daemon {

// Reads the keys into `config`; throws ConfigError naming the origin (file), the key and the
// expected value.
void parse_access_config(const toml::table& table, DaemonConfig& config, const std::string& origin);

// The [auth] and [server] keys parse_access_config reads, for a strict check of unknown keys.
const std::vector<std::string>& access_config_keys();

}  // namespace rheovane::daemon
