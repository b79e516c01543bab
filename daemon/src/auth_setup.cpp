// AccessControl: the start and stop of access control (see access.hpp).
#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "rheovane/daemon/access.hpp"
#include "rheovane/protocols/token_paths.hpp"

namespace rheovane::daemon {
namespace {

std::filesystem::path tokens_file_for(const AuthOptions& auth) {
  if (!auth.tokens_file.empty()) return auth.tokens_file;
  const auto fallback = token_paths::tokens_file();
  return std::filesystem::exists(fallback) ? fallback : std::filesystem::path{};
}

Authenticate authenticate_with(std::shared_ptr<TokenStore> tokens) {
  return [tokens](std::string_view token) -> std::optional<Caller> {
    const auto identity = tokens->authenticate(token);
    if (!identity) return std::nullopt;
    return Caller{identity->name, std::string(role_name(identity->role))};
  };
}

}  // namespace

bool is_loopback_address(const std::string& address) { return address.rfind("127.", 0) == 0 || address == "::1"; }

AccessControl::AccessControl(jsonrpc::Dispatcher& dispatcher, DaemonConfig& config, std::string token_file,
                             std::string config_origin)
    : token_file_option_(std::move(token_file)), address_(config.server.address), auth_on_(config.auth.mode != "none") {
  if (!auth_on_ && !is_loopback_address(address_)) {
    throw std::runtime_error(fmt::format(
        "refusing to listen on {} with [auth] mode = \"none\": anyone who can reach that address could drive the "
        "shaker; use tokens (remove mode = \"none\"), or listen on 127.0.0.1 and reach it through an SSH tunnel "
        "(docs/SECURITY.md)",
        address_));
  }
  const auto audit_file = config.auth.audit_file.empty() ? config.runs_dir / "audit.jsonl" : config.auth.audit_file;
  journal_ = std::make_shared<AuditJournal>(audit_file);
  Audit::install(journal_);
  Audit::record("config.load", "ok", config_origin.empty() ? "defaults (no --config)" : config_origin,
                jsonrpc::json{{"auth_mode", config.auth.mode}, {"address", address_}});

  tokens_ = std::make_shared<TokenStore>(tokens_file_for(config.auth));
  install_authorizer(dispatcher);
  dispatcher.set_observer(audit_observer(journal_));
  register_token_api(dispatcher, *tokens_);
  register_audit_api(dispatcher, journal_);
  if (auth_on_) {
    local_token_ = tokens_->add_ephemeral("local-operator", Role::operator_);
    config.server.authenticate = authenticate_with(tokens_);
  } else {
    // Loopback only (checked above): every caller is the local user, as before tokens existed.
    config.server.authenticate = [](std::string_view) { return std::optional<Caller>(Caller{"local", "admin"}); };
  }
  config.server.on_refused = [journal = journal_](const std::string& what, const std::string& peer, const std::string& detail) {
    if (what != "auth.refused" && what != "origin.refused") return;  // floods are logged, not journaled
    journal->record(AuditEntry{what, "", "", peer, "", nullptr, "refused", detail});
  };
}

std::filesystem::path AccessControl::announce(std::uint16_t port, const std::string& rig) {
  if (auth_on_) {
    written_token_file_ = token_file_option_.empty() ? token_paths::local_token_file(port)
                                                     : std::filesystem::path(token_file_option_);
    write_private_token_file(written_token_file_, local_token_);
    spdlog::info("access: operator token for local use in {} (rheovane reads it by itself)", written_token_file_.string());
    if (!tokens_->file().empty()) spdlog::info("access: tokens file {}", tokens_->file().string());
  } else {
    spdlog::warn("access: [auth] mode = \"none\": every local program may drive the rig");
  }
  Audit::record("daemon.start", "ok", rig, jsonrpc::json{{"address", address_}, {"port", port}});
  return written_token_file_;
}

AccessControl::~AccessControl() {
  Audit::record("daemon.stop", "ok", "");
  if (!written_token_file_.empty()) ::unlink(written_token_file_.c_str());
  Audit::install(nullptr);
}

}  // namespace rheovane::daemon
