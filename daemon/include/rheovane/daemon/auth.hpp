#pragma once
// Who may talk to rheovaned: bearer tokens, each with a name and a role, kept as SHA-256 hashes
// (never the token itself) in a private file; the role table that says which role each JSON-RPC
// method needs; and the Dispatcher authorizer that enforces it. The transport authenticates (it
// sees the Authorization header) and puts the identity in the CallContext; the authorizer only
// reads the CallContext, so handlers never check roles themselves.
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {

// Ordered: each role may do everything the ones before it may.
enum class Role { none, observer, operator_, admin };

std::string_view role_name(Role role);
// "observer" | "operator" | "admin"; nullopt for anything else.
std::optional<Role> parse_role(std::string_view text);

struct Identity {
  std::string name;
  Role role = Role::none;
};

// One row of the tokens file: the token's name, its role and the hex SHA-256 of the token.
struct TokenRecord {
  std::string name;
  Role role = Role::none;
  std::string sha256_hex;
};

class AuthError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The tokens a daemon accepts: the rows of a tokens file (reread when the file changes, so
// `rheovaned token revoke` takes effect on the next request) plus tokens held in memory only
// (the local operator token made at start). Thread-safe.
class TokenStore {
 public:
  // file empty: memory only. Throws AuthError when the file exists but is readable by group or
  // others, or is malformed (naming the file and line).
  explicit TokenStore(std::filesystem::path file = {});

  // A new random token named `name` with `role`, its hash written to the file; returns the token
  // (the only time it exists in clear). Throws AuthError when the name is taken or invalid.
  std::string add(const std::string& name, Role role);
  // A token kept in memory only (never written); replaces one of the same name.
  std::string add_ephemeral(const std::string& name, Role role);
  // False when no token has that name. Revokes file and memory tokens alike.
  bool revoke(const std::string& name);
  [[nodiscard]] std::vector<TokenRecord> list() const;
  // The identity of a presented token, comparing hashes in constant time; nullopt if unknown.
  [[nodiscard]] std::optional<Identity> authenticate(std::string_view token) const;
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }

 private:
  void reload_if_changed() const;
  void save() const;

  std::filesystem::path file_;
  mutable std::mutex mutex_;
  mutable std::vector<TokenRecord> from_file_;
  mutable std::filesystem::file_time_type loaded_mtime_{};
  mutable std::uintmax_t loaded_size_ = 0;
  std::vector<TokenRecord> in_memory_;
};

std::string sha256_hex(std::string_view data);
// 32 random bytes from OpenSSL's RAND_bytes, as "rv1_" + 64 hex digits.
std::string new_token();
// Reads a tokens file (see TokenStore); throws AuthError naming the file and line.
std::vector<TokenRecord> read_tokens_file(const std::filesystem::path& file);
// Writes it atomically with mode 0600.
void write_tokens_file(const std::filesystem::path& file, const std::vector<TokenRecord>& tokens);

// --- the role table (contract C6) ---

// The role a method needs: observer for reads, operator for what drives the rig, admin for the
// rest (a method missing from the table is admin-only).
Role required_role(std::string_view method);
// True for the methods whose calls go to the audit trail (they change the rig or the daemon).
bool is_journaled(std::string_view method);
// Installs the authorizer (-32004 without identity, -32005 for a role too low) on `dispatcher`.
void install_authorizer(jsonrpc::Dispatcher& dispatcher);
// token.list, token.add, token.revoke (admin) over `tokens`.
void register_token_api(jsonrpc::Dispatcher& dispatcher, TokenStore& tokens);

// --- local use (the default paths are in rheovane/protocols/token_paths.hpp, shared with the CLI) ---

// Writes `token` alone on one line to `file` (mode 0600, parent made 0700 when created).
void write_private_token_file(const std::filesystem::path& file, const std::string& token);

}  // namespace rheovane::daemon
