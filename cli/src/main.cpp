// rheovane: the technician's command-line client of rheovaned.
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "audit_command.hpp"
#include "commands.hpp"
#include "exit_codes.hpp"
#include "guarded.hpp"
#include "plot_command.hpp"
#include "queue_command.hpp"
#include "watch_command.hpp"
#if __has_include("analyze_command.hpp")
#include "analyze_command.hpp"
#define RHEOVANE_HAVE_ANALYZE 1
#endif

namespace {

// The word that should have named a command, when none did: the first argument that is neither
// an option nor the value of one of the global options that take a value.
std::string unknown_command_word(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--url" || a == "--timeout-ms" || a == "--token") {
      ++i;
      continue;
    }
    if (!a.empty() && a[0] != '-') return a;
  }
  return {};
}

std::string command_names(CLI::App& app) {
  std::string names;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
  }
  return names;
}

bool is_command(CLI::App& app, const std::string& word) {
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    if (sub->check_name(word)) return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rheovane: run sweeps on the vane rheometer and look at their results"};
  app.set_version_flag("--version", "rheovane " RHEOVANE_VERSION);
  app.require_subcommand(1);
  // Every option's --help line shows its default (subcommands inherit this).
  app.option_defaults()->always_capture_default();
  rheovane::cli::GlobalOptions global;
  int exit_code = rheovane::cli::exit_code::ok;
  app.add_option("--url", global.url, "rheovaned address (http://host:port, or https://host:port for TLS)")->envname("RHEOVANE_URL");
  app.add_option("--timeout-ms", global.timeout_ms, "deadline for each request, ms")->check(CLI::Range(1, 600000));
  app.add_flag("--json", global.json_output, "print results (and errors) as JSON instead of tables")
      ->each([](const std::string&) { rheovane::cli::json_errors() = true; });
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
  rheovane::cli::add_plot_command(app, global, exit_code);
  rheovane::cli::add_queue_command(app, global, exit_code);
#ifdef RHEOVANE_HAVE_ANALYZE
  rheovane::cli::add_analyze_command(app, exit_code, global.json_output);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const std::string word = unknown_command_word(argc, argv);
    if (app.get_subcommands().empty() && !word.empty() && !is_command(app, word)) {
      std::cerr << "rheovane: unknown command '" << word << "'; the commands are " << command_names(app)
                << " ('rheovane --help' says what each does)\n";
      return rheovane::cli::exit_code::usage;
    }
    const int rc = app.exit(e);
    return rc == 0 ? 0 : rheovane::cli::exit_code::usage;
  }
  return exit_code;
}
