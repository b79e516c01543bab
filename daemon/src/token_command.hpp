#pragma once
// `rheovaned token add NAME --role ROLE | list | revoke NAME [--tokens FILE]`: manages the
// tokens file (hashes only) without a running daemon; a running daemon rereads the file on the
// next request, so a revoked token stops working at once.
#include <CLI/CLI.hpp>

#include <string>

namespace rheovane::daemon {

struct TokenCommand {
  std::string name;
  std::string role;
  std::string tokens_file;  // --tokens; "" for the config's [auth] tokens_file or the default
  CLI::App* add = nullptr;
  CLI::App* list = nullptr;
  CLI::App* revoke = nullptr;
};

// Adds the `token` subcommand to `app`; returns it (main runs run_token_command when parsed).
CLI::App* add_token_command(CLI::App& app, TokenCommand& command);
// Exit status: 0 done, 1 refused (name taken, unknown, file unusable), with the reason on stderr.
int run_token_command(const TokenCommand& command, const std::string& config_path);

}  // namespace rheovane::daemon
