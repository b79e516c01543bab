#pragma once
// The [acquisition] table of rheovaned.toml: settling test, early end of the dwell, ring sizes,
// RT hygiene. Every key is optional (defaults: acq_loop.hpp / acq_settle.hpp, justified in
// docs/performance/acquisition.md); a wrong value throws ConfigError naming file and key.
#include <filesystem>
#include <string>
#include <string_view>

#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/daemon/config.hpp"

namespace rheovane::daemon {

acq::LoopOptions parse_acquisition_options(std::string_view toml_text, const std::string& origin);
acq::LoopOptions load_acquisition_options(const std::filesystem::path& path);

}  // namespace rheovane::daemon
