#include "rheovane/daemon/config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <sstream>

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

std::string text(const toml::table& t, std::string_view key, const std::string& fallback, const std::string& origin) {
  auto view = t.at_path(key);
  if (!view) return fallback;
  auto v = view.value<std::string>();
  if (!v) throw ConfigError(origin + ": '" + std::string(key) + "' must be a string");
  return *v;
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

}  // namespace

DaemonConfig parse_config(std::string_view toml_text, const std::string& origin) {
  toml::table t;
  try {
    t = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin << ":" << e.source().begin.line << ": not valid TOML: " << e.description();
    throw ConfigError(os.str());
  }
  DaemonConfig c;
  c.server.address = text(t, "server.address", c.server.address, origin);
  c.server.port = static_cast<std::uint16_t>(number(t, "server.port", c.server.port, 0, 65535, origin));
  c.server.threads = static_cast<int>(number(t, "server.threads", c.server.threads, 1, 64, origin));
  c.server.timeout_s = static_cast<int>(number(t, "server.timeout_s", c.server.timeout_s, 1, 3600, origin));
  c.runs_dir = text(t, "storage.runs_dir", c.runs_dir.string(), origin);
  c.log_level = text(t, "log.level", c.log_level, origin);
  c.log_file = text(t, "log.file", "", origin);

  RigLimits& l = c.limits;
  l.min_frequency_hz = number(t, "limits.min_frequency_hz", l.min_frequency_hz, 0.1, 1e5, origin);
  l.max_frequency_hz = number(t, "limits.max_frequency_hz", l.max_frequency_hz, l.min_frequency_hz, 1e5, origin);
  l.min_amplitude_m = number(t, "limits.min_amplitude_mm", l.min_amplitude_m * 1e3, 0.0, 100.0, origin) * 1e-3;
  l.max_amplitude_m = number(t, "limits.max_amplitude_mm", l.max_amplitude_m * 1e3, 0.0, 100.0, origin) * 1e-3;
  l.max_acceleration_m_s2 = number(t, "limits.max_acceleration_m_s2", l.max_acceleration_m_s2, 0.0, 1e6, origin);
  l.max_motor_voltage_v = number(t, "limits.max_motor_voltage_v", l.max_motor_voltage_v, 0.0, 60.0, origin);
  l.max_motor_current_a = number(t, "limits.max_motor_current_a", l.max_motor_current_a, 0.0, 10.0, origin);
  l.max_dwell_s = number(t, "limits.max_dwell_s", l.max_dwell_s, 0.001, 1e6, origin);

  SweepDefaults& s = c.sweep;
  s.settle_s = number(t, "sweep.settle_s", s.settle_s, 0.0, l.max_settle_s, origin);
  s.dwell_s = number(t, "sweep.dwell_s", s.dwell_s, 0.001, l.max_dwell_s, origin);
  s.motor_voltage_v = number(t, "sweep.motor_voltage_v", s.motor_voltage_v, 0.0, l.max_motor_voltage_v, origin);
  s.motor_current_limit_a = number(t, "sweep.motor_current_limit_a", s.motor_current_limit_a, 0.0, l.max_motor_current_a, origin);
  s.psd_nperseg = static_cast<std::size_t>(number(t, "sweep.psd_nperseg", static_cast<double>(s.psd_nperseg), 16, 1 << 20, origin));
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
