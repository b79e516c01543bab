#pragma once
// The CLI's subcommands that talk to rheovaned: sweep, status, runs, show, abort, pause, resume, reset.
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace rheovane::cli {

struct GlobalOptions {
  std::string url = "http://127.0.0.1:7410";
  int timeout_ms = 5000;
  bool json_output = false;
};

// Parses "30:700:20" (start:stop:step, Hz) or "30,50,70" into a list; throws
// std::invalid_argument naming the expected form.
std::vector<double> parse_frequency_spec(const std::string& spec);

void add_daemon_commands(CLI::App& app, GlobalOptions& global, int& exit_code);

}  // namespace rheovane::cli
