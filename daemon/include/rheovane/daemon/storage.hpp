#pragma once
// One HDF5 file per run, NeXus-style (NXentry, NXdata omega(f), NXlog per stream). The file is
// written as RUN.h5.part while the sweep runs, a point group at a time (flushed, so a crash
// keeps every completed point), and renamed to RUN.h5 only once complete: a reader never sees
// a half-written .h5. Beside the .part, a journal (run_journal.hpp) holds every point as well, synced
// before add_point returns: what the run recovery rebuilds the file from after a crash.
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/daemon/h5.hpp"
#include "rheovane/daemon/run.hpp"
#include "rheovane/daemon/run_journal.hpp"

namespace rheovane::daemon {

class RunWriter {
 public:
  enum class Journal { kept, none };
  // Creates DIR/ID.h5.part with the run's metadata, and its journal DIR/ID.h5.journal.
  RunWriter(const std::filesystem::path& directory, const RunRecord& run);
  // Creates `part` (renamed to `final_path` by finish()); the run recovery writes without a journal.
  RunWriter(std::filesystem::path part, std::filesystem::path final_path, const RunRecord& run, Journal journal);
  // Opens an existing .part to finish it in place (a run file from before journals); throws h5::Error.
  static std::unique_ptr<RunWriter> reopen(const std::filesystem::path& part, const std::filesystem::path& final_path);
  ~RunWriter();
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  // The journal record first (synced), then the HDF5 point group (flushed).
  void add_point(const PointResult& point);
  // Writes omega(f), the transitions, the end time and status, closes, syncs, renames to the final
  // path and removes the journal.
  std::filesystem::path finish(const RunRecord& run);

  [[nodiscard]] const std::filesystem::path& partial_path() const { return part_; }
  [[nodiscard]] hid_t points_group() const { return points_.id(); }

 private:
  RunWriter(std::filesystem::path part, std::filesystem::path final_path);
  void create(const RunRecord& run);

  std::filesystem::path part_, final_;
  h5::Handle file_, entry_, points_;
  std::unique_ptr<RunJournal> journal_;
};

// The runs directory: lists and loads finished runs from their files.
class RunStore {
 public:
  explicit RunStore(std::filesystem::path directory);
  [[nodiscard]] const std::filesystem::path& directory() const { return dir_; }
  // A fresh id, unique in the directory: run-YYYYMMDD-HHMMSS-N.
  std::string new_run_id();
  // Summaries of every finished run, newest first.
  [[nodiscard]] std::vector<json> list() const;
  // The run summary with its points, read back from the file; nullopt if unknown.
  [[nodiscard]] std::optional<json> load(const std::string& id) const;
  [[nodiscard]] std::filesystem::path path_of(const std::string& id) const { return dir_ / (id + ".h5"); }

 private:
  std::filesystem::path dir_;
  mutable std::mutex mutex_;
  int counter_ = 0;
};

// Reads a run file back into a summary (used by RunStore and by tests).
json read_run_file(const std::filesystem::path& path, bool with_points);
// The point summaries kept in a run file's point groups (attributes), in index order.
std::vector<PointSummary> read_point_summaries(hid_t points_group);

}  // namespace rheovane::daemon
