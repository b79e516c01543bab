#pragma once
// Access control at the daemon's start and stop, so main() stays a few lines: checks [auth]
// against the listen address, opens the audit journal, loads the tokens, makes the local
// operator token, installs the authorizer, the audit observer and the token and audit methods,
// and writes the local token file once the port is bound (removed again at stop).
#include <filesystem>
#include <memory>
#include <string>

#include "rheovane/daemon/audit.hpp"
#include "rheovane/daemon/auth.hpp"
#include "rheovane/daemon/config.hpp"

namespace rheovane::daemon {

class AccessControl {
 public:
  // Before the server starts; fills config.server.authenticate and on_refused. token_file: the
  // --token-file option ("" for the default, keyed by port). Throws std::runtime_error when the
  // config is unsafe (auth none on a non-loopback address) or a file cannot be used.
  AccessControl(jsonrpc::Dispatcher& dispatcher, DaemonConfig& config, std::string token_file, std::string config_origin);
  ~AccessControl();  // journals daemon.stop, removes the local token file
  AccessControl(const AccessControl&) = delete;
  AccessControl& operator=(const AccessControl&) = delete;

  // After the server is bound: writes the local token (alone on one line) and journals
  // daemon.start. Returns the token file ("" in mode none).
  std::filesystem::path announce(std::uint16_t port, const std::string& rig);

 private:
  std::shared_ptr<TokenStore> tokens_;
  std::shared_ptr<AuditJournal> journal_;
  std::string token_file_option_;
  std::filesystem::path written_token_file_;
  std::string local_token_;
  std::string address_;
  bool auth_on_ = true;
};

// True for 127.0.0.0/8 and ::1 (what "loopback only" means for [auth] mode = "none").
bool is_loopback_address(const std::string& address);

}  // namespace rheovane::daemon
