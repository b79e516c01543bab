#pragma once
// rheovaned's configuration: a TOML file (config/rheovaned.toml) overridden by command-line
// options. Errors name the file, the key and the expected value.
#include <filesystem>
#include <stdexcept>
#include <string>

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

struct DaemonConfig {
  ServerOptions server;
  std::filesystem::path runs_dir = "runs";
  std::string log_level = "info";
  std::filesystem::path log_file;  // empty: console only
  RigLimits limits;
  SweepDefaults sweep;
  // [interlocks]; max_acceleration_m_s2 and max_motor_current_a are taken from [limits].
  InterlockLimits interlocks;
  double supervisor_rate_hz = 50.0;  // [interlocks] rate_hz: evaluations per second (>= 20)
};

DaemonConfig load_config(const std::filesystem::path& path);
DaemonConfig parse_config(std::string_view toml_text, const std::string& origin);

}  // namespace rheovane::daemon
