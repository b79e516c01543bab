#pragma once
// `rheovane watch`: a live terminal view of a running sweep. Subscribes on the daemon's
// WebSocket (live.subscribe) and shows the rolling omega with its error, the Delta Z
// spectrum's strongest lines per segment, each finished point with its regime, and the sweep's
// running f1/f2. Stops on Ctrl-C, after --count notifications or --duration seconds (so
// scripts and tests can run it), or when the daemon goes away.
#include <CLI/CLI.hpp>

#include "commands.hpp"

namespace rheovane::cli {

void add_watch_command(CLI::App& app, GlobalOptions& g, int& exit_code);

}  // namespace rheovane::cli
