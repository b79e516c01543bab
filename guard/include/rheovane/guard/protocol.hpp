#pragma once
// The words between rheovaned and its dead-man guard. The daemon holds one end of a socket pair,
// the guard the other (its fd 3). The guard says it is ready on its stdout once it has read the
// config; the daemon says goodbye only after it made the rig safe itself. The end of the socket
// without that word means the daemon died (kill -9, a crash, the OOM killer, systemd's watchdog):
// the guard then switches the outputs off.
#include <string_view>

namespace rheovane::guard {

inline constexpr std::string_view ready_word = "ready";   // guard -> daemon, on the guard's stdout
inline constexpr std::string_view goodbye_word = "bye";   // daemon -> guard: outputs are off, go
inline constexpr int daemon_fd = 3;                       // where the guard finds its end
// The guard's line in the report file (one JSON object per line) when it acted.
inline constexpr std::string_view died_event = "daemon_died";
inline constexpr std::string_view off_now_event = "outputs_off";  // rheovane-guard --off-now (ExecStopPost)

}  // namespace rheovane::guard
