// The audit journal: one JSON object per line, appended with O_APPEND and fsync'd, so entries
// from several threads never interleave and an acknowledged entry is on disk.
#include "rheovane/daemon/audit.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <deque>
#include <fstream>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "rheovane/daemon/auth.hpp"

namespace rheovane::daemon {
namespace {

using jsonrpc::json;

std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  return fmt::format("{:%Y-%m-%dT%H:%M:%S}.{:03d}Z", fmt::gmtime(std::chrono::system_clock::to_time_t(now)), ms);
}

// The last sequence number in an existing journal, so numbering carries on across restarts.
std::uint64_t last_seq(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  if (last.empty()) return 0;
  const auto parsed = json::parse(last, nullptr, false);
  return parsed.is_object() ? parsed.value("seq", std::uint64_t{0}) : 0;
}

std::mutex installed_mutex;
std::shared_ptr<AuditJournal> installed;

}  // namespace

AuditJournal::AuditJournal(std::filesystem::path file) : file_(std::move(file)) {
  if (file_.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(file_.parent_path(), ec);
  }
  next_seq_ = last_seq(file_) + 1;
  fd_ = ::open(file_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0600);
  if (fd_ < 0) {
    throw std::runtime_error(fmt::format("cannot open the audit journal '{}': {}; set [auth] audit_file to a writable path",
                                         file_.string(), std::strerror(errno)));
  }
}

AuditJournal::~AuditJournal() {
  if (fd_ >= 0) ::close(fd_);
}

void AuditJournal::record(const AuditEntry& entry) {
  const std::lock_guard lock(mutex_);
  json line{{"seq", next_seq_},       {"time", utc_now()},    {"action", entry.action},
            {"principal", entry.principal}, {"role", entry.role}, {"peer", entry.peer},
            {"method", entry.method}, {"params", entry.params}, {"outcome", entry.outcome},
            {"detail", entry.detail}};
  const std::string text = line.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  const bool written = ::write(fd_, text.data(), text.size()) == static_cast<ssize_t>(text.size()) && ::fsync(fd_) == 0;
  if (!written) {
    ++failed_writes_;
    spdlog::error("audit: cannot append to '{}' ({}): entry lost: {}", file_.string(), std::strerror(errno), text);
    return;
  }
  ++next_seq_;
}

json AuditJournal::list(const std::string& since, std::size_t limit) const {
  const std::lock_guard lock(mutex_);
  std::ifstream in(file_);
  std::deque<json> kept;
  std::string line;
  while (std::getline(in, line)) {
    auto entry = json::parse(line, nullptr, false);
    if (!entry.is_object()) continue;  // a line torn by a crash mid-write
    // ISO 8601 UTC strings of one format order as their times do.
    if (!since.empty() && entry.value("time", std::string()) < since) continue;
    kept.push_back(std::move(entry));
    if (kept.size() > limit) kept.pop_front();
  }
  json entries = json::array();
  for (auto& e : kept) entries.push_back(std::move(e));
  return entries;
}

std::size_t AuditJournal::failed_writes() const {
  const std::lock_guard lock(mutex_);
  return failed_writes_;
}

void Audit::install(std::shared_ptr<AuditJournal> journal) {
  const std::lock_guard lock(installed_mutex);
  installed = std::move(journal);
}

std::shared_ptr<AuditJournal> Audit::journal() {
  const std::lock_guard lock(installed_mutex);
  return installed;
}

void Audit::record(const AuditEntry& entry) {
  if (auto j = journal()) j->record(entry);
}

void Audit::record(const std::string& action, const std::string& outcome, const std::string& detail, json params) {
  AuditEntry entry;
  entry.action = action;
  entry.outcome = outcome;
  entry.detail = detail;
  entry.params = std::move(params);
  record(entry);
}

void register_audit_api(jsonrpc::Dispatcher& dispatcher, std::shared_ptr<AuditJournal> journal) {
  dispatcher.add(
      "audit.list",
      [journal](const json& params, const jsonrpc::CallContext&) {
        const std::string since = jsonrpc::optional_string(params, "since", "");
        const auto limit = static_cast<std::size_t>(jsonrpc::optional_integer(params, "limit", 100, 1, 10000));
        return json{{"entries", journal->list(since, limit)}, {"file", journal->file().string()}};
      },
      {"The audit trail: who did what to the rig or the daemon, refused attempts included, oldest first",
       json::array({json{{"name", "since"}, {"required", false},
                         {"description", "only entries at or after this UTC time (ISO 8601, e.g. 2026-12-16T20:00:00Z)"},
                         {"schema", {{"type", "string"}}}},
                    json{{"name", "limit"}, {"required", false},
                         {"description", "at most this many entries, the newest (default 100, at most 10000)"},
                         {"schema", {{"type", "integer"}}}}}),
       {{"name", "audit"}, {"schema", {{"type", "object"}}}}});
}

jsonrpc::Dispatcher::Observer audit_observer(std::shared_ptr<AuditJournal> journal) {
  return [journal](const std::string& method, const json& params, const jsonrpc::CallContext& ctx,
                   const jsonrpc::CallOutcome& outcome) {
    const bool refused = !outcome.ok && (outcome.code == jsonrpc::code::unauthenticated ||
                                         outcome.code == jsonrpc::code::forbidden);
    if (!refused && !is_journaled(method)) return;
    AuditEntry entry;
    entry.action = refused ? "auth.refused" : method;
    entry.principal = ctx.principal;
    entry.role = ctx.role;
    entry.peer = ctx.peer;
    entry.method = method;
    // Token methods' params are names and roles only; a token's value is never a parameter.
    entry.params = params;
    entry.outcome = outcome.ok ? "ok" : (refused ? "refused" : "error");
    entry.detail = outcome.message;
    journal->record(entry);
  };
}

}  // namespace rheovane::daemon
