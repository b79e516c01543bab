#include "rheovane/daemon/acq_config.hpp"
#include "rheovane/daemon/config.hpp"
#include "rheovane/daemon/config_keys.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace rheovane::daemon {
namespace {

double number(const toml::table& t, const char* key, double fallback, double lo, double hi, const std::string& origin) {
  auto view = t[key];
  if (!view) return fallback;
  auto v = view.value<double>();
  if (!v || !std::isfinite(*v) || *v < lo || *v > hi) {
    std::ostringstream os;
    os << origin << ": 'acquisition." << key << "' must be a number in [" << lo << ", " << hi << "]";
    throw ConfigError(os.str());
  }
  return *v;
}

bool boolean(const toml::table& t, const char* key, bool fallback, const std::string& origin) {
  auto view = t[key];
  if (!view) return fallback;
  auto v = view.value<bool>();
  if (!v) throw ConfigError(origin + ": 'acquisition." + key + "' must be true or false");
  return *v;
}

}  // namespace

acq::LoopOptions parse_acquisition_options(std::string_view toml_text, const std::string& origin) {
  toml::table root;
  try {
    root = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin << ":" << e.source().begin.line << ": not valid TOML: " << e.description();
    throw ConfigError(os.str());
  }
  acq::LoopOptions o;
  const toml::table* a = root["acquisition"].as_table();
  if (!a) return o;
  acq::SettleOptions& s = o.settle;
  if (auto test = (*a)["settle_test"]) {
    const auto v = test.value<std::string>();
    if (!v || (*v != "stationary" && *v != "fixed")) {
      throw ConfigError(origin + ": 'acquisition.settle_test' must be \"stationary\" or \"fixed\"");
    }
    s.stationary_test = *v == "stationary";
  }
  s.min_s = number(*a, "settle_min_s", s.min_s, 0.0, 3600.0, origin);
  s.block_s = number(*a, "settle_block_s", s.block_s, 1e-3, 60.0, origin);
  s.blocks = static_cast<int>(number(*a, "settle_blocks", s.blocks, 2, acq::StationarityTest::max_blocks, origin));
  if (s.blocks % 2) throw ConfigError(origin + ": 'acquisition.settle_blocks' must be even (two halves are compared)");
  s.z = number(*a, "settle_z", s.z, 0.0, 100.0, origin);
  s.rel_tol = number(*a, "settle_rel_tol", s.rel_tol, 0.0, 1.0, origin);
  s.abs_tol_rad_s = number(*a, "settle_abs_tol_rad_s", s.abs_tol_rad_s, 0.0, 100.0, origin);
  s.target_stderr_rad_s = number(*a, "target_stderr_rad_s", s.target_stderr_rad_s, 0.0, 100.0, origin);
  s.min_dwell_s = number(*a, "min_dwell_s", s.min_dwell_s, 0.0, 3600.0, origin);
  s.early_end_needs_converged = boolean(*a, "early_end_needs_converged", s.early_end_needs_converged, origin);
  o.storage_ring_samples =
      static_cast<std::size_t>(number(*a, "storage_ring_samples", static_cast<double>(o.storage_ring_samples), 1024, 1 << 28, origin));
  o.analysis_ring_samples =
      static_cast<std::size_t>(number(*a, "analysis_ring_samples", static_cast<double>(o.analysis_ring_samples), 1024, 1 << 28, origin));
  o.live_interval_s = number(*a, "live_interval_s", o.live_interval_s, 1e-3, 10.0, origin);
  o.rt.sched_fifo = boolean(*a, "sched_fifo", o.rt.sched_fifo, origin);
  o.rt.priority = static_cast<int>(number(*a, "priority", o.rt.priority, 1, 99, origin));
  o.rt.lock_memory = boolean(*a, "lock_memory", o.rt.lock_memory, origin);
  if (auto cpus = (*a)["cpus"]) {
    const toml::array* arr = cpus.as_array();
    if (!arr) throw ConfigError(origin + ": 'acquisition.cpus' must be an array of CPU numbers, e.g. [1]");
    for (const auto& c : *arr) {
      const auto v = c.value<std::int64_t>();
      if (!v || *v < 0 || *v > 1023) throw ConfigError(origin + ": 'acquisition.cpus' entries must be CPU numbers 0..1023");
      o.rt.cpus.push_back(static_cast<int>(*v));
    }
  }
  return o;
}

acq::LoopOptions load_acquisition_options(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path.string() + ": cannot read the configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_acquisition_options(ss.str(), path.string());
}

}  // namespace rheovane::daemon

namespace rheovane::daemon {

// Next to the reader above, so a new [acquisition] key is declared where it is read.
void declare_acquisition_config_keys(keys::KnownKeys& known) {
  known.declare("acquisition", {"settle_test", "settle_min_s", "settle_block_s", "settle_blocks", "settle_z", "settle_rel_tol",
                                "settle_abs_tol_rad_s", "target_stderr_rad_s", "min_dwell_s", "early_end_needs_converged",
                                "storage_ring_samples", "analysis_ring_samples", "live_interval_s", "sched_fifo", "priority",
                                "lock_memory", "cpus"});
}

}  // namespace rheovane::daemon
