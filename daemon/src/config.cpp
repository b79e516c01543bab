// rheovaned's config file: typed, range-checked reads of [server], [storage], [log], [limits] and
// [sweep], and the start-up check that refuses any key or table no part of the daemon reads.
#include "rheovane/daemon/config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <mutex>
#include <sstream>

#include "rheovane/daemon/config_keys.hpp"
#include "auth_config.hpp"
#include "tls_context.hpp"

namespace rheovane::daemon {
namespace {

double number(const toml::table& t, std::string_view key, double fallback, double lo, double hi, const std::string& origin) {
  auto view = t.at_path(key);
  if (!view) return fallback;
  auto v = view.value<double>();
  if (!v || !std::isfinite(*v) || *v < lo || *v > hi) {
    std::ostringstream os;
    os << origin << ": '" << key << "' must be a number in [" << lo << ", " << hi << "]";
    throw ConfigError(os.str());
  }
  return *v;
}

// A count (points, bytes, levels): a TOML integer within [lo, hi].
long long integer(const toml::table& t, std::string_view key, long long fallback, long long lo, long long hi,
                  const std::string& origin) {
  auto view = t.at_path(key);
  if (!view) return fallback;
  auto v = view.value_exact<std::int64_t>();
  if (!v || *v < lo || *v > hi) {
    throw ConfigError(origin + ": '" + std::string(key) + "' must be a whole number in [" + std::to_string(lo) + ", " +
                      std::to_string(hi) + "]");
  }
  return *v;
}

std::string text(const toml::table& t, std::string_view key, const std::string& fallback, const std::string& origin) {
  auto view = t.at_path(key);
  if (!view) return fallback;
  auto v = view.value<std::string>();
  if (!v) throw ConfigError(origin + ": '" + std::string(key) + "' must be a string");
  return *v;
}

// [server] tls_cert / tls_key: both or neither, and checked here (readable, PEM, the key the
// certificate's) so a wrong file stops the start with the config's name in the message.
void parse_server_tls(const toml::table& t, ServerOptions& s, const std::string& origin) {
  s.tls_cert = text(t, "server.tls_cert", s.tls_cert, origin);
  s.tls_key = text(t, "server.tls_key", s.tls_key, origin);
  if (!s.tls()) return;
  if (s.tls_cert.empty() || s.tls_key.empty()) {
    throw ConfigError(origin + ": [server] has " + (s.tls_cert.empty() ? "tls_key but no tls_cert" : "tls_cert but no tls_key") +
                      ": TLS needs both, the certificate and its private key (PEM files); give both or remove the other");
  }
  try {
    (void)load_tls_context(s.tls_cert, s.tls_key);
  } catch (const std::runtime_error& e) {
    throw ConfigError(origin + ": " + e.what());
  }
}

void parse_server(const toml::table& t, DaemonConfig& c, const std::string& origin) {
  c.server.address = text(t, "server.address", c.server.address, origin);
  c.server.port = static_cast<std::uint16_t>(number(t, "server.port", c.server.port, 0, 65535, origin));
  c.server.threads = static_cast<int>(number(t, "server.threads", c.server.threads, 1, 64, origin));
  c.server.timeout_s = static_cast<int>(number(t, "server.timeout_s", c.server.timeout_s, 1, 3600, origin));
  jsonrpc::DispatcherLimits& r = c.rpc;
  // Depth: the API needs about 4 levels; above a few thousand a deep value could again reach the
  // stack limits of the recursive walks (copy, dump) the pre-scan protects.
  r.max_depth = static_cast<std::size_t>(integer(t, "server.rpc_max_depth", static_cast<long long>(r.max_depth), 8, 1000, origin));
  r.max_batch = static_cast<std::size_t>(integer(t, "server.rpc_max_batch", static_cast<long long>(r.max_batch), 1, 1000000, origin));
  r.max_reply_bytes = static_cast<std::size_t>(
      integer(t, "server.rpc_max_reply_bytes", static_cast<long long>(r.max_reply_bytes), 1024, 1LL << 32, origin));
  parse_server_tls(t, c.server, origin);
}

void parse_limits(const toml::table& t, RigLimits& l, const std::string& origin) {
  l.min_frequency_hz = number(t, "limits.min_frequency_hz", l.min_frequency_hz, 0.1, 1e5, origin);
  l.max_frequency_hz = number(t, "limits.max_frequency_hz", l.max_frequency_hz, l.min_frequency_hz, 1e5, origin);
  l.min_amplitude_m = number(t, "limits.min_amplitude_mm", l.min_amplitude_m * 1e3, 0.0, 100.0, origin) * 1e-3;
  l.max_amplitude_m = number(t, "limits.max_amplitude_mm", l.max_amplitude_m * 1e3, 0.0, 100.0, origin) * 1e-3;
  l.max_acceleration_m_s2 = number(t, "limits.max_acceleration_m_s2", l.max_acceleration_m_s2, 0.0, 1e6, origin);
  l.max_motor_voltage_v = number(t, "limits.max_motor_voltage_v", l.max_motor_voltage_v, 0.0, 60.0, origin);
  l.max_motor_current_a = number(t, "limits.max_motor_current_a", l.max_motor_current_a, 0.0, 10.0, origin);
  l.max_dwell_s = number(t, "limits.max_dwell_s", l.max_dwell_s, 0.001, 1e6, origin);
  l.max_settle_s = number(t, "limits.max_settle_s", l.max_settle_s, 0.0, 1e6, origin);
  l.max_repeats = static_cast<int>(integer(t, "limits.max_repeats", l.max_repeats, 1, 100000, origin));
  l.max_points = static_cast<std::size_t>(integer(t, "limits.max_points", static_cast<long long>(l.max_points), 1, 1000000, origin));
  l.max_run_hours = number(t, "limits.max_run_hours", l.max_run_hours, 0.001, 24.0 * 366, origin);
}

void parse_sweep(const toml::table& t, const RigLimits& l, SweepDefaults& s, const std::string& origin) {
  s.settle_s = number(t, "sweep.settle_s", s.settle_s, 0.0, l.max_settle_s, origin);
  s.dwell_s = number(t, "sweep.dwell_s", s.dwell_s, 0.001, l.max_dwell_s, origin);
  s.motor_voltage_v = number(t, "sweep.motor_voltage_v", s.motor_voltage_v, 0.0, l.max_motor_voltage_v, origin);
  s.motor_current_limit_a = number(t, "sweep.motor_current_limit_a", s.motor_current_limit_a, 0.0, l.max_motor_current_a, origin);
  s.psd_nperseg = static_cast<std::size_t>(number(t, "sweep.psd_nperseg", static_cast<double>(s.psd_nperseg), 16, 1 << 20, origin));
}

// [interlocks]: what the supervisor trips or suspends on during a run (docs/SAFETY.md).
void parse_interlocks(const toml::table& t, DaemonConfig& c, const std::string& origin) {
  InterlockLimits& i = c.interlocks;
  i.max_acceleration_m_s2 = c.limits.max_acceleration_m_s2;
  i.max_motor_current_a = c.limits.max_motor_current_a;
  i.acceleration_margin = number(t, "interlocks.acceleration_margin", i.acceleration_margin, 0.0, 1.0, origin);
  i.max_vane_speed_rad_s = number(t, "interlocks.max_vane_speed_rad_s", i.max_vane_speed_rad_s, 0.01, 1e4, origin);
  i.setpoint_tolerance = number(t, "interlocks.setpoint_tolerance", i.setpoint_tolerance, 1e-6, 1.0, origin);
  i.sensor_silent_s = number(t, "interlocks.sensor_silent_s", i.sensor_silent_s, 0.01, 600.0, origin);
  i.live_stalled_s = number(t, "interlocks.live_stalled_s", i.live_stalled_s, 0.05, 600.0, origin);
  i.instrument_silent_s = number(t, "interlocks.instrument_silent_s", i.instrument_silent_s, 0.05, 600.0, origin);
  i.suspend_invalid_s = number(t, "interlocks.suspend_invalid_s", i.suspend_invalid_s, 0.01, i.sensor_silent_s, origin);
  i.suspend_clear_s = number(t, "interlocks.suspend_clear_s", i.suspend_clear_s, 0.0, 3600.0, origin);
  c.supervisor_rate_hz = number(t, "interlocks.rate_hz", c.supervisor_rate_hz, 20.0, 1000.0, origin);
}

// Keys other files declared (declare_config_keys), kept for known_config_keys().
struct Declarations {
  std::mutex mutex;
  keys::KnownKeys known;
};

Declarations& declarations() {
  static Declarations d;  // function-local: safe from other files' static initialisers
  return d;
}

void declare_own_keys(keys::KnownKeys& k) {
  k.declare("server", {"address", "port", "threads", "timeout_s", "rpc_max_depth", "rpc_max_batch", "rpc_max_reply_bytes",
                       "tls_cert", "tls_key"});
  k.declare("storage", {"runs_dir"});
  k.declare("shaker", {"calibration_file"});  // calibration.hpp
  k.declare("log", {"level", "file"});
  k.declare("limits", {"min_frequency_hz", "max_frequency_hz", "min_amplitude_mm", "max_amplitude_mm", "max_acceleration_m_s2",
                       "max_motor_voltage_v", "max_motor_current_a", "max_dwell_s", "max_settle_s", "max_repeats",
                       "max_points", "max_run_hours"});
  k.declare("interlocks", {"rate_hz", "acceleration_margin", "max_vane_speed_rad_s", "setpoint_tolerance", "sensor_silent_s",
                           "live_stalled_s", "instrument_silent_s", "suspend_invalid_s", "suspend_clear_s"});
  k.declare("deadman", {"enabled", "guard", "give_up_s"});  // read by deadman.cpp
  k.declare("sweep", {"settle_s", "dwell_s", "motor_voltage_v", "motor_current_limit_a", "psd_nperseg"});
}

}  // namespace

bool declare_config_keys(const std::string& table, std::initializer_list<std::string_view> names) {
  auto& d = declarations();
  std::lock_guard lock(d.mutex);
  d.known.declare(table, names);
  return true;
}

bool declare_open_config_table(const std::string& table) {
  auto& d = declarations();
  std::lock_guard lock(d.mutex);
  d.known.declare_open(table);
  return true;
}

keys::KnownKeys known_config_keys() {
  keys::KnownKeys k;
  {
    auto& d = declarations();
    std::lock_guard lock(d.mutex);
    k = d.known;
  }
  declare_own_keys(k);
  declare_acquisition_config_keys(k);
  for (const std::string& dotted : access_config_keys()) {
    const auto dot = dotted.find('.');
    k.declare(dotted.substr(0, dot), {std::string_view(dotted).substr(dot + 1)});
  }
  k.declare_open("rig");  // drivers::parse_rig_config refuses its own unknown keys
  return k;
}

void refuse_unknown_config_keys(const toml::table& root, const std::string& origin) {
  const auto unknown = known_config_keys().unknown(root);
  if (unknown.empty()) return;
  throw ConfigError(keys::describe(unknown, origin) +
                    "\nrheovaned reads no such key: fix the spelling or the table (config/rheovaned.toml lists every key)");
}

DaemonConfig parse_config(std::string_view toml_text, const std::string& origin) {
  toml::table t;
  try {
    t = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin << ":" << e.source().begin.line << ": not valid TOML: " << e.description();
    throw ConfigError(os.str());
  }
  refuse_unknown_config_keys(t, origin);
  DaemonConfig c;
  parse_server(t, c, origin);
  parse_access_config(t, c, origin);
  c.runs_dir = text(t, "storage.runs_dir", c.runs_dir.string(), origin);
  c.log_level = text(t, "log.level", c.log_level, origin);
  c.log_file = text(t, "log.file", "", origin);
  c.shaker_calibration_file = text(t, "shaker.calibration_file", "", origin);
  parse_limits(t, c.limits, origin);
  parse_sweep(t, c.limits, c.sweep, origin);
  parse_interlocks(t, c, origin);
  return c;
}

DaemonConfig load_config(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot open config file '" + path.string() + "': check the path or omit --config");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_config(buffer.str(), path.string());
}

}  // namespace rheovane::daemon
