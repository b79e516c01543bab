#pragma once
// At start, rheovaned recovers the runs an earlier daemon left open (it died: kill -9, a crash,
// a power cut). Each RUN.h5.part becomes RUN.h5 with state "interrupted", every point the journal
// holds, and the reason it knows: the dead-man guard's line (deadman.jsonl) when the guard acted,
// else "daemon ended without closing the run". run.list, run.get and `rheovane runs` then show it.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace rheovane::daemon {

// What the recovery did with one open run.
enum class RecoverySource {
  journal,           // rebuilt from its journal
  part_file,         // a .part without a journal (written before journals), finished in place
  already_finished,  // killed between the rename and the journal's removal: only that removed
  not_begun,         // killed while its files were being created: nothing to recover, removed
  not_recovered,     // unreadable: its files are kept as *.damaged for inspection
};
// "journal", "part file", "already finished", "not begun", "not recovered" (for the log).
std::string_view to_string(RecoverySource s);

struct RecoveredRun {
  std::string id;
  std::string file;     // the .h5 written, empty when it could not be recovered
  std::size_t points = 0;
  RecoverySource source = RecoverySource::not_recovered;
  std::string message;  // the state message written into the run, or why it could not be recovered
};

// Recovers every interrupted run in `runs_dir`; logs each. Never throws for one bad run: a file
// that cannot be read is kept as RUN.h5.part.damaged (and RUN.h5.journal.damaged) for inspection
// and reported.
std::vector<RecoveredRun> recover_interrupted_runs(const std::filesystem::path& runs_dir,
                                                   const std::filesystem::path& deadman_report);

}  // namespace rheovane::daemon
