#pragma once
// rheovaned's configuration: a TOML file (config/rheovaned.toml) overridden by command-line
// options. Errors name the file, the key and the expected value; a key or table nothing reads is
// refused with its line and the name it probably meant (config_keys.hpp).
#include <filesystem>
#include <optional>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include "rheovane/protocols/jsonrpc.hpp"

#include "rheovane/daemon/interlocks.hpp"
#include "rheovane/daemon/limits.hpp"
#include "rheovane/daemon/rpc_server.hpp"

namespace rheovane::daemon {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SweepDefaults {
  double settle_s = 1.0;
  double dwell_s = 2.0;
  double motor_voltage_v = 3.0;
  double motor_current_limit_a = 0.5;
  std::size_t psd_nperseg = 1024;
};

// [auth]: who may call the daemon (auth.hpp, docs/SECURITY.md).
struct AuthOptions {
  std::string mode = "token";         // "token" | "none" ("none" only on a loopback address)
  std::filesystem::path tokens_file;  // hashes; empty: token_paths::tokens_file() if it exists
  std::filesystem::path audit_file;   // empty: <runs_dir>/audit.jsonl
};

struct DaemonConfig {
  ServerOptions server;
  jsonrpc::DispatcherLimits rpc;  // [server] rpc_max_depth, rpc_max_batch, rpc_max_reply_bytes
  AuthOptions auth;
  std::filesystem::path runs_dir = "runs";
  std::string log_level = "info";
  std::filesystem::path log_file;  // empty: console only
  // [shaker] calibration_file: the measured mm-per-Vpp table (calibration.hpp). Empty: the wire
  // emulation uses <runs_dir>/shaker-calibration.toml; the lab rig its [rig.shaker] calibration_file.
  std::filesystem::path shaker_calibration_file;
  RigLimits limits;
  SweepDefaults sweep;
  // [interlocks]; max_acceleration_m_s2 and max_motor_current_a are taken from [limits].
  InterlockLimits interlocks;
  double supervisor_rate_hz = 50.0;  // [interlocks] rate_hz: evaluations per second (>= 20)
  // Not from the file: the material an emulated rig holds (its scene's), set at start. A sweep
  // that names another is refused (it would be recorded wrongly); one that names none takes it.
  std::optional<std::string> rig_material;
  std::string rig_material_origin;  // e.g. "scene scenes/surrogate-steel.toml"
};

DaemonConfig load_config(const std::filesystem::path& path);
// Parses and checks every key of the file against known_config_keys() (ConfigError naming file,
// line, key and the close match for the first keys nothing reads).
DaemonConfig parse_config(std::string_view toml_text, const std::string& origin);

// Declares keys of a config table (a new table, or additions to an existing one such as
// [server]) so the start-up check accepts them. Call it from a namespace-scope initialiser in the
// file that reads those keys, so the declaration lives next to its reader:
//   const bool guard_keys_declared = rheovane::daemon::declare_config_keys("guard", {"heartbeat_s"});
// Returns true (for that initialiser). Thread-safe; declarations only add.
bool declare_config_keys(const std::string& table, std::initializer_list<std::string_view> keys);
// A table whose reader refuses its own unknown keys (e.g. [rig], checked by the drivers).
bool declare_open_config_table(const std::string& table);

}  // namespace rheovane::daemon
