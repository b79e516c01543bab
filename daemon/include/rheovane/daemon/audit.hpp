#pragma once
// The audit trail: an append-only JSON-lines journal of every action that changes the rig or the
// daemon (sweep start/abort/pause/resume, rig.reset, tokens, refused calls, config load, daemon
// start and stop, interlock trips, safe-off), one line per entry, fsync'd before record()
// returns, so a line that was acknowledged survives a crash.
//
// Any component journals through the static Audit::record(): main() opens the journal once; when
// none is open (unit tests of other components) record() does nothing.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "rheovane/protocols/jsonrpc.hpp"

namespace rheovane::daemon {

struct AuditEntry {
  std::string action;     // "sweep.start", "daemon.start", "interlock.trip", "auth.refused", ...
  std::string principal;  // token name; "" when none (the daemon itself, or an unauthenticated peer)
  std::string role;       // "observer" | "operator" | "admin" | ""
  std::string peer;       // "127.0.0.1:53012"; "" for the daemon's own actions
  std::string method;     // the JSON-RPC method, when the action is a call
  jsonrpc::json params = nullptr;
  std::string outcome = "ok";  // "ok", "refused", "error", or a component's own word ("tripped")
  std::string detail;          // the error message, the reason, the values that tripped
};

class AuditJournal {
 public:
  // Opens (creates, mode 0600) the journal for appending; throws std::runtime_error naming it.
  explicit AuditJournal(std::filesystem::path file);
  ~AuditJournal();
  AuditJournal(const AuditJournal&) = delete;
  AuditJournal& operator=(const AuditJournal&) = delete;

  // Appends one line {seq, time, ...entry} and fsyncs it. Thread-safe. A failing write is logged
  // and counted, never thrown at the caller (a full disk must not stop an abort).
  void record(const AuditEntry& entry);
  // Entries with time >= since (ISO 8601 UTC, as written; "" for all), the newest `limit`,
  // oldest first.
  [[nodiscard]] jsonrpc::json list(const std::string& since, std::size_t limit) const;
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }
  [[nodiscard]] std::size_t failed_writes() const;

 private:
  std::filesystem::path file_;
  mutable std::mutex mutex_;
  int fd_ = -1;
  std::uint64_t next_seq_ = 1;
  std::size_t failed_writes_ = 0;
};

// The process-wide journal, for components that have no handle on one.
class Audit {
 public:
  static void install(std::shared_ptr<AuditJournal> journal);
  static std::shared_ptr<AuditJournal> journal();
  // Journals `entry` when a journal is installed; otherwise nothing.
  static void record(const AuditEntry& entry);
  // The daemon's own action (no caller): action, outcome and detail only.
  static void record(const std::string& action, const std::string& outcome, const std::string& detail,
                     jsonrpc::json params = nullptr);
};

// audit.list {since?, limit?} (operator) over `journal`.
void register_audit_api(jsonrpc::Dispatcher& dispatcher, std::shared_ptr<AuditJournal> journal);
// A Dispatcher observer that journals the calls that change state (auth.hpp's is_journaled) and
// every refused call (-32004, -32005).
jsonrpc::Dispatcher::Observer audit_observer(std::shared_ptr<AuditJournal> journal);

}  // namespace rheovane::daemon
