#pragma once
// The CLI's subcommands that talk to rheovaned: sweep, status, runs, show, abort, pause, resume, reset.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rheovane::cli {

struct GlobalOptions {
  std::string url = "http://127.0.0.1:7410";
  int timeout_ms = 5000;
  bool json_output = false;
};

// Parses "30:700:20" (start:stop:step, Hz) or "30,50,70" into a list; throws
// std::invalid_argument naming the expected form.
std::vector<double> parse_frequency_spec(const std::string& spec);

// The sweep's options on `command` (sweep, queue add); the function returned builds sweep.start's
// params from what was parsed (std::invalid_argument for a bad --freq). required: --amplitude-mm
// and --freq must be given (queue add checks them itself: an operator step has neither).
std::function<nlohmann::json()> add_sweep_options(CLI::App* command, bool required);

void add_daemon_commands(CLI::App& app, GlobalOptions& global, int& exit_code);

}  // namespace rheovane::cli
