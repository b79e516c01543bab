#pragma once
// `rheovane audit [--since TIME] [--limit N]`: the daemon's audit trail (audit.list), who did
// what to the rig and the daemon, refused attempts included.
#include <CLI/CLI.hpp>

#include "commands.hpp"

namespace rheovane::cli {

void add_audit_command(CLI::App& app, GlobalOptions& global, int& exit_code);

}  // namespace rheovane::cli
