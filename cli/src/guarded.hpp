#pragma once
// One daemon interaction of a CLI command, its failures mapped to the documented exit codes with
// one message on stderr (README: exit codes of `rheovane`). Shared by every subcommand.
#include <iostream>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "exit_codes.hpp"
#include "rpc_client.hpp"

namespace rheovane::cli {

// Set by main from --json: a script that asked for JSON gets its errors as JSON on stdout too.
inline bool& json_errors() {
  static bool on = false;
  return on;
}

// Reports one failure: a line on `err` after `who`, or as JSON an object on `out`
// {"error": {"message", "exit_code", "rpc_code"?}}. Returns the exit code.
inline int report_failure(std::ostream& out, std::ostream& err, bool as_json, const char* who, const std::string& message,
                          int exit, std::optional<int> rpc_code = std::nullopt) {
  if (as_json) {
    nlohmann::json e = {{"message", message}, {"exit_code", exit}};
    if (rpc_code) e["rpc_code"] = *rpc_code;
    out << nlohmann::json{{"error", e}}.dump(2) << "\n";
  } else {
    err << who << ": " << message << "\n";
  }
  return exit;
}

// The same for the daemon commands, on stdout/stderr, as JSON under --json.
inline int report_failure(const std::string& message, int exit, std::optional<int> rpc_code = std::nullopt) {
  return report_failure(std::cout, std::cerr, json_errors(), "rheovane", message, exit, rpc_code);
}

// Runs one daemon interaction, mapping failures to exit codes and messages (report_failure).
template <class F>
int guarded(F&& body) {
  try {
    return body();
  } catch (const RpcCallError& e) {
    const int exit = e.code() == -32602 || e.code() == -32600 ? exit_code::usage : exit_code::daemon_error;
    return report_failure(std::string("the daemon refused: ") + e.what() + " (code " + std::to_string(e.code()) + ")", exit,
                          e.code());
  } catch (const ProtocolError& e) {
    // Something answered, but not as rheovaned would: not "unreachable".
    return report_failure(e.what(), exit_code::daemon_error);
  } catch (const ConnectionError& e) {
    return report_failure(e.what(), exit_code::unreachable);
  } catch (const std::invalid_argument& e) {
    return report_failure(e.what(), exit_code::usage);
  }
}

}  // namespace rheovane::cli
