// [auth] and the [server] limits, read from the daemon's TOML config.
#include "auth_config.hpp"

#include <cmath>

#include <fmt/format.h>

namespace rheovane::daemon {
namespace {

double number_at(const toml::table& t, std::string_view key, double fallback, double lo, double hi, const std::string& origin) {
  const auto view = t.at_path(key);
  if (!view) return fallback;
  const auto v = view.value<double>();
  if (!v || !std::isfinite(*v) || *v < lo || *v > hi) {
    throw ConfigError(fmt::format("{}: '{}' must be a number in [{}, {}]", origin, key, lo, hi));
  }
  return *v;
}

std::string text_at(const toml::table& t, std::string_view key, const std::string& fallback, const std::string& origin) {
  const auto view = t.at_path(key);
  if (!view) return fallback;
  const auto v = view.value<std::string>();
  if (!v) throw ConfigError(fmt::format("{}: '{}' must be a string", origin, key));
  return *v;
}

std::vector<std::string> strings_at(const toml::table& t, std::string_view key, const std::string& origin) {
  std::vector<std::string> out;
  const auto view = t.at_path(key);
  if (!view) return out;
  const auto* array = view.as_array();
  if (!array) throw ConfigError(fmt::format("{}: '{}' must be an array of strings, e.g. [\"http://lab-pc:8080\"]", origin, key));
  for (const auto& item : *array) {
    const auto s = item.value<std::string>();
    if (!s) throw ConfigError(fmt::format("{}: every entry of '{}' must be a string", origin, key));
    out.push_back(*s);
  }
  return out;
}

template <class Int>
Int whole(const toml::table& t, std::string_view key, Int fallback, double lo, double hi, const std::string& origin) {
  return static_cast<Int>(number_at(t, key, static_cast<double>(fallback), lo, hi, origin));
}

}  // namespace

void parse_access_config(const toml::table& t, DaemonConfig& c, const std::string& origin) {
  AuthOptions& a = c.auth;
  a.mode = text_at(t, "auth.mode", a.mode, origin);
  if (a.mode != "token" && a.mode != "none") {
    throw ConfigError(fmt::format("{}: 'auth.mode' must be \"token\" or \"none\", got \"{}\"", origin, a.mode));
  }
  a.tokens_file = text_at(t, "auth.tokens_file", a.tokens_file.string(), origin);
  a.audit_file = text_at(t, "auth.audit_file", a.audit_file.string(), origin);

  ServerOptions& s = c.server;
  s.body_limit = whole<std::size_t>(t, "server.body_limit_bytes", s.body_limit, 1024, 1 << 30, origin);
  s.header_timeout_s = whole<int>(t, "server.header_timeout_s", s.header_timeout_s, 1, 3600, origin);
  s.ws_idle_timeout_s = whole<int>(t, "server.ws_idle_timeout_s", s.ws_idle_timeout_s, 1, 86400, origin);
  s.queue_limit = whole<std::size_t>(t, "server.queue_limit", s.queue_limit, 1, 1e6, origin);
  s.workers = whole<int>(t, "server.workers", s.workers, 1, 64, origin);
  s.worker_queue_limit = whole<std::size_t>(t, "server.worker_queue_limit", s.worker_queue_limit, 1, 1e6, origin);
  s.max_connections = whole<std::size_t>(t, "server.max_connections", s.max_connections, 1, 1e6, origin);
  s.max_connections_per_address =
      whole<std::size_t>(t, "server.max_connections_per_address", s.max_connections_per_address, 1, 1e6, origin);
  s.rate_per_s = number_at(t, "server.rate_per_s", s.rate_per_s, 0.1, 1e7, origin);
  s.rate_burst = number_at(t, "server.rate_burst", s.rate_burst, 1, 1e7, origin);
  s.allowed_origins = strings_at(t, "server.allowed_origins", origin);
}

const std::vector<std::string>& access_config_keys() {
  static const std::vector<std::string> keys{
      "auth.mode",           "auth.tokens_file",       "auth.audit_file",        "server.body_limit_bytes",
      "server.header_timeout_s", "server.ws_idle_timeout_s", "server.workers",   "server.worker_queue_limit", "server.queue_limit",
      "server.max_connections", "server.max_connections_per_address", "server.rate_per_s", "server.rate_burst",
      "server.allowed_origins"};
  return keys;
}

}  // namespace rheovane::daemon
