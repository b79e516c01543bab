#pragma once
// The CLI's exit codes: scripts can rely on these.
namespace rheovane::cli::exit_code {
constexpr int ok = 0;
constexpr int usage = 2;           // bad arguments, or the daemon rejected the parameters (-32602)
constexpr int unreachable = 3;     // no daemon at the URL, or it did not answer in time
constexpr int daemon_error = 4;    // the daemon refused (busy, unknown run, hardware error), or a non-JSON-RPC answer
constexpr int sweep_failed = 5;    // the sweep ran but ended failed or aborted
}  // namespace rheovane::cli::exit_code
