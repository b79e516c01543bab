#pragma once
// A pseudo-terminal for a virtual serial instrument: the master side (non-blocking) for the
// instrument, the slave path for the driver, and the slave held open in raw mode so the line
// discipline never echoes the instrument's output back to it before the driver sets raw mode.
#include <string>

namespace rheovane::sim::instruments {

struct RawPty {
  int master = -1;
  int slave_keepalive = -1;
  std::string slave_path;
};

// Throws std::runtime_error naming `who` when the system has no pseudo-terminals to give.
RawPty open_raw_pty(const std::string& who);

}  // namespace rheovane::sim::instruments
