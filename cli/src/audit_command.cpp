// The `audit` subcommand: one line per journal entry (time, outcome, principal/role, action,
// peer, detail), or the entries as JSON with --json.
#include "audit_command.hpp"

#include <iostream>
#include <memory>

#include "exit_codes.hpp"
#include "guarded.hpp"
#include "rpc_client.hpp"

namespace rheovane::cli {
namespace {

void print_entry(const json& e) {
  const std::string who = e.value("principal", std::string()).empty()
                              ? std::string("-")
                              : e.value("principal", std::string()) + "/" + e.value("role", std::string());
  std::cout << e.value("time", std::string()) << "  " << e.value("outcome", std::string()) << "  " << who << "  "
            << e.value("action", std::string());
  if (const auto peer = e.value("peer", std::string()); !peer.empty()) std::cout << "  from " << peer;
  if (const auto params = e.value("params", json()); params.is_object() && !params.empty()) std::cout << "  " << params.dump();
  if (const auto detail = e.value("detail", std::string()); !detail.empty()) std::cout << "  (" << detail << ")";
  std::cout << "\n";
}

int list_audit(const GlobalOptions& g, const std::string& since, int limit) {
  return guarded([&] {
    RpcClient client(g.url, std::chrono::milliseconds(g.timeout_ms));
    json params{{"limit", limit}};
    if (!since.empty()) params["since"] = since;
    const json result = client.call("audit.list", params);
    if (g.json_output) {
      std::cout << result.dump(2) << "\n";
      return exit_code::ok;
    }
    for (const auto& e : result.value("entries", json::array())) print_entry(e);
    return exit_code::ok;
  });
}

}  // namespace

void add_audit_command(CLI::App& app, GlobalOptions& global, int& exit_code) {
  auto* audit = app.add_subcommand("audit", "show the audit trail: who started, aborted, reset; refused attempts");
  auto since = std::make_shared<std::string>();
  auto limit = std::make_shared<int>(50);
  audit->add_option("--since", *since, "only entries at or after this UTC time, e.g. 2026-12-16T20:00:00Z");
  audit->add_option("--limit", *limit, "at most this many entries, the newest (default 50)")->check(CLI::Range(1, 10000));
  audit->callback([since, limit, &global, &exit_code] { exit_code = list_audit(global, *since, *limit); });
}

}  // namespace rheovane::cli
