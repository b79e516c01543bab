#pragma once
// `rheovaned check --config FILE [--drive --yes]`: the bring-up check a technician runs first on
// the lab rig (docs/DRIVERS.md, "Bring-up check"). No sweep and no server: it identifies each
// instrument, reads the settings that matter as found and after the drivers' own setup, checks
// that the calibration covers the [limits] band, measures the encoder's rate and the laser's
// noise at rest, and only with --drive --yes drives the shaker at a small amplitude for a
// couple of seconds to compare the laser's amplitude with the calibration. One line per check
// (OK / WARN / FAIL / SKIP, with what to fix); the outputs end off whatever happens.
#include <CLI/CLI.hpp>

#include <iosfwd>
#include <string>
#include <vector>

namespace rheovane::daemon {

struct CheckCommand {
  bool drive = false;        // --drive: the one step that switches an output on
  bool yes = false;          // --yes: confirms --drive (the shaker moves)
  double rest_s = 2.0;       // --rest-seconds: how long the sensors are read at rest
  double drive_s = 2.0;      // how long the shaker is driven
  double drive_hz = 0.0;     // --drive-hz; 0: inside the calibrated band, near 60 Hz
  double drive_mm = 0.0;     // --drive-mm; 0: small and safe (see choose_drive in the .cpp)
};

enum class Verdict { ok, warn, fail, skip };

// One line of the report.
struct CheckLine {
  Verdict verdict = Verdict::ok;
  std::string instrument;  // "shaker generator", "config", ...
  std::string what;        // "identity", "output load", ...
  std::string detail;      // what was found, and on WARN/FAIL what to do
};
std::string format_line(const CheckLine& line);

// Adds the `check` subcommand to `app` (it takes the top-level --config); main runs
// run_check_command when it was parsed.
CLI::App* add_check_command(CLI::App& app, CheckCommand& command);
// Exit status: 0 when no check failed, 1 when one did, 2 when the config cannot be used.
int run_check_command(const CheckCommand& command, const std::string& config_path, std::ostream& out);

}  // namespace rheovane::daemon
