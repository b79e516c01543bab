#pragma once
// One daemon interaction of a CLI command, its failures mapped to the documented exit codes with
// one message on stderr (README: exit codes of `rheovane`). Shared by every subcommand.
#include <iostream>
#include <stdexcept>

#include "exit_codes.hpp"
#include "rpc_client.hpp"

namespace rheovane::cli {

// Runs one daemon interaction, mapping failures to exit codes and messages on stderr.
template <class F>
int guarded(F&& body) {
  try {
    return body();
  } catch (const RpcCallError& e) {
    std::cerr << "rheovane: the daemon refused: " << e.what() << " (code " << e.code() << ")\n";
    return e.code() == -32602 || e.code() == -32600 ? exit_code::usage : exit_code::daemon_error;
  } catch (const ProtocolError& e) {
    // Something answered, but not as rheovaned would: not "unreachable".
    std::cerr << "rheovane: " << e.what() << "\n";
    return exit_code::daemon_error;
  } catch (const ConnectionError& e) {
    std::cerr << "rheovane: " << e.what() << "\n";
    return exit_code::unreachable;
  } catch (const std::invalid_argument& e) {
    std::cerr << "rheovane: " << e.what() << "\n";
    return exit_code::usage;
  }
}

}  // namespace rheovane::cli
