#pragma once
// `rheovane queue ...`: the daemon's plan queue (docs/QUEUE.md). `queue` or `queue list` shows it
// with the rig time it will take; `queue add` takes the same options as `sweep` (plus --count for
// repeats, --amplitudes-mm for an amplitude series, --operator for a step that waits for a person);
// start, stop [--now], rm ID, mv ID POS, clear, continue, show ID edit and drive it.
#include <CLI/CLI.hpp>

#include "commands.hpp"

namespace rheovane::cli {

void add_queue_command(CLI::App& app, GlobalOptions& global, int& exit_code);

}  // namespace rheovane::cli
