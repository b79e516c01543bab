#pragma once
// One HDF5 file per run, NeXus-style (NXentry, NXdata omega(f), NXlog per stream). The file is
// written as RUN.h5.part while the sweep runs, a point group at a time (flushed, so a crash
// keeps every completed point), and renamed to RUN.h5 only once complete: a reader never sees
// a half-written .h5.
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/daemon/h5.hpp"
#include "rheovane/daemon/run.hpp"

namespace rheovane::daemon {

class RunWriter {
 public:
  // Creates DIR/ID.h5.part with the run's metadata.
  RunWriter(const std::filesystem::path& directory, const RunRecord& run);
  ~RunWriter();
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  void add_point(const PointResult& point);
  // Writes omega(f), the transitions, the end time and status, closes, renames to DIR/ID.h5.
  std::filesystem::path finish(const RunRecord& run);

  [[nodiscard]] const std::filesystem::path& partial_path() const { return part_; }

 private:
  std::filesystem::path part_, final_;
  h5::Handle file_, entry_, points_;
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

}  // namespace rheovane::daemon
