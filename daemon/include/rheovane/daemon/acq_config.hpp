#pragma once
// The [acquisition] table of rheovaned.toml: settling test, early end of the dwell, ring sizes,
// RT hygiene. Every key is optional (defaults: acq_loop.hpp / acq_settle.hpp, justified in
// docs/performance/acquisition.md); a wrong value throws ConfigError (config.hpp) naming file and
// key. Not included here: the loop's headers stay clear of the daemon's run and config types.
#include <filesystem>
#include <string>
#include <string_view>

#include "rheovane/daemon/acq_loop.hpp"

namespace rheovane::daemon {

acq::LoopOptions parse_acquisition_options(std::string_view toml_text, const std::string& origin);
acq::LoopOptions load_acquisition_options(const std::filesystem::path& path);

}  // namespace rheovane::daemon
