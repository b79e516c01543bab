#pragma once
// At start, rheovaned recovers the runs an earlier daemon left open (it died: kill -9, a crash,
// a power cut). Each RUN.h5.part becomes RUN.h5 with state "interrupted", every point the journal
// holds, and the reason it knows: the dead-man guard's line (deadman.jsonl) when the guard acted,
// else "daemon ended without closing the run". run.list, run.get and `rheovane runs` then show it.
#include <filesystem>
#include <string>
#include <vector>

namespace rheovane::daemon {

struct RecoveredRun {
  std::string id;
  std::string file;     // the .h5 written, empty when it could not be recovered
  std::size_t points = 0;
  std::string source;   // "journal" | "part file" | "already finished" | "not begun"
  std::string message;  // the state message written into the run, or why it could not be recovered
};

// Recovers every interrupted run in `runs_dir`; logs each. Never throws for one bad run: a file
// that cannot be read is kept as RUN.h5.part.damaged for inspection and reported.
std::vector<RecoveredRun> recover_interrupted_runs(const std::filesystem::path& runs_dir,
                                                   const std::filesystem::path& deadman_report);

}  // namespace rheovane::daemon
