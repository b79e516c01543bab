#pragma once
// `rheovane analyze omega|psd|transitions FILE`: the analysis layer on a user's own data, run
// locally (no daemon). FILE is CSV (time,value; or frequency,omega[,error] for transitions)
// or a run's HDF5 file (/entry/points/point_NNN/{theta,dz}/{time,value[,valid]} and
// /entry/data/{frequency,omega,omega_errors}). Results are CSV on stdout, or JSON with --json.
#include <CLI/CLI.hpp>

#include <iosfwd>
#include <string>
#include <vector>

namespace rheovane::cli {

// Adds the `analyze` subcommand; its callbacks set exit_code (0 ok, 2 bad input or options).
void add_analyze_command(CLI::App& app, int& exit_code, const bool& json_output);

// The same command line without a process around it (for tests): args are what follows
// `rheovane analyze`; output and errors go to the given streams; returns the exit code.
int run_analyze(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace rheovane::cli
