// rheovane: the technician's command-line client of rheovaned.
#include <CLI/CLI.hpp>

#include <cstdlib>

#include "audit_command.hpp"
#include "commands.hpp"
#include "exit_codes.hpp"
#include "watch_command.hpp"
#if __has_include("analyze_command.hpp")
#include "analyze_command.hpp"
#define RHEOVANE_HAVE_ANALYZE 1
#endif

int main(int argc, char** argv) {
  CLI::App app{"rheovane: run sweeps on the vane rheometer and look at their results"};
  app.require_subcommand(1);
  rheovane::cli::GlobalOptions global;
  int exit_code = rheovane::cli::exit_code::ok;
  app.add_option("--url", global.url, "rheovaned address (http://host:port, or https://host:port for TLS)")->envname("RHEOVANE_URL");
  app.add_option("--timeout-ms", global.timeout_ms, "deadline for each request, ms")->check(CLI::Range(1, 600000));
  app.add_flag("--json", global.json_output, "print results as JSON instead of tables");
  // The clients read RHEOVANE_TOKEN (rpc_client.hpp's find_token), so --token reaches them all.
  app.add_option_function<std::string>(
      "--token", [](const std::string& token) { ::setenv("RHEOVANE_TOKEN", token.c_str(), 1); },
      "bearer token for a remote daemon (or set RHEOVANE_TOKEN); default: the local daemon's own");
  // Likewise RHEOVANE_CAFILE (tls_client.hpp) for https:// URLs.
  app.add_option_function<std::string>(
      "--cafile", [](const std::string& path) { ::setenv("RHEOVANE_CAFILE", path.c_str(), 1); },
      "PEM certificate to trust for an https:// daemon (its own self-signed one; or set RHEOVANE_CAFILE); "
      "default: the system's trusted certificates");
  rheovane::cli::add_daemon_commands(app, global, exit_code);
  rheovane::cli::add_watch_command(app, global, exit_code);
  rheovane::cli::add_audit_command(app, global, exit_code);
#ifdef RHEOVANE_HAVE_ANALYZE
  rheovane::cli::add_analyze_command(app, exit_code);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : rheovane::cli::exit_code::usage;
  }
  return exit_code;
}
