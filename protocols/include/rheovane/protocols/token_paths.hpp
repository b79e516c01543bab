#pragma once
// Where rheovaned and rheovane look for their token files by default, in one header so that the
// daemon writes the local operator token exactly where the CLI will read it. Paths only (reads
// the environment, touches no file).
#include <cstdlib>
#include <filesystem>
#include <string>

namespace rheovane::token_paths {

inline std::filesystem::path from_env(const char* variable, const char* below_home) {
  if (const char* value = std::getenv(variable); value && *value) return std::filesystem::path(value) / "rheovane";
  const char* home = std::getenv("HOME");
  return std::filesystem::path(home && *home ? home : "/tmp") / below_home / "rheovane";
}

// $XDG_RUNTIME_DIR/rheovane (private to the user, cleared at logout), else
// $XDG_STATE_HOME/rheovane, else $HOME/.local/state/rheovane.
inline std::filesystem::path state_dir() {
  if (const char* runtime = std::getenv("XDG_RUNTIME_DIR"); runtime && *runtime) {
    return std::filesystem::path(runtime) / "rheovane";
  }
  return from_env("XDG_STATE_HOME", ".local/state");
}

// The local operator token of the daemon listening on `port`: keyed by port so that several
// daemons (parallel tests) never read each other's.
inline std::filesystem::path local_token_file(unsigned port) {
  return state_dir() / ("token-" + std::to_string(port));
}

// The tokens file (hashes) rheovaned reads when the config names none, and `rheovaned token`
// edits without --tokens: $XDG_CONFIG_HOME/rheovane/tokens, else $HOME/.config/rheovane/tokens.
inline std::filesystem::path tokens_file() { return from_env("XDG_CONFIG_HOME", ".config") / "tokens"; }

}  // namespace rheovane::token_paths
