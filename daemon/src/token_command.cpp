// The `rheovaned token` subcommand (see token_command.hpp).
#include "token_command.hpp"

#include <iostream>

#include "rheovane/daemon/auth.hpp"
#include "rheovane/daemon/config.hpp"
#include "rheovane/protocols/token_paths.hpp"

namespace rheovane::daemon {
namespace {

std::filesystem::path resolve_tokens_file(const TokenCommand& command, const std::string& config_path) {
  if (!command.tokens_file.empty()) return command.tokens_file;
  if (!config_path.empty()) {
    const auto config = load_config(config_path);
    if (!config.auth.tokens_file.empty()) return config.auth.tokens_file;
  }
  return token_paths::tokens_file();
}

}  // namespace

CLI::App* add_token_command(CLI::App& app, TokenCommand& command) {
  auto* token = app.add_subcommand("token", "manage the tokens file (names, roles and hashes; see docs/SECURITY.md)");
  token->require_subcommand(1);
  const auto tokens_option = [&](CLI::App* sub) {
    sub->add_option("--tokens", command.tokens_file,
                    "tokens file (default: the config's [auth] tokens_file, else ~/.config/rheovane/tokens)");
  };
  command.add = token->add_subcommand("add", "add a token; prints it, alone on the last line, this once");
  command.add->add_option("name", command.name, "the token's name (who holds it), e.g. alice or lab-pc")->required();
  command.add->add_option("--role", command.role, "observer, operator or admin")
      ->required()
      ->check(CLI::IsMember({"observer", "operator", "admin"}));
  tokens_option(command.add);
  command.list = token->add_subcommand("list", "list the tokens' names and roles");
  tokens_option(command.list);
  command.revoke = token->add_subcommand("revoke", "revoke a token: requests carrying it are refused from now on");
  command.revoke->add_option("name", command.name, "the token's name")->required();
  tokens_option(command.revoke);
  return token;
}

int run_token_command(const TokenCommand& command, const std::string& config_path) {
  try {
    const auto file = resolve_tokens_file(command, config_path);
    TokenStore tokens(file);
    if (command.add->parsed()) {
      const std::string token = tokens.add(command.name, *parse_role(command.role));
      std::cout << "token '" << command.name << "' (role " << command.role << ") added to " << file.string()
                << "; it is shown once, on the next line:\n"
                << token << "\n";
      return 0;
    }
    if (command.revoke->parsed()) {
      if (!tokens.revoke(command.name)) {
        std::cerr << "rheovaned token: no token named '" << command.name << "' in " << file.string()
                  << " (see 'rheovaned token list')\n";
        return 1;
      }
      std::cout << "token '" << command.name << "' revoked in " << file.string() << "\n";
      return 0;
    }
    for (const auto& t : tokens.list()) std::cout << t.name << " " << role_name(t.role) << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "rheovaned token: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace rheovane::daemon
