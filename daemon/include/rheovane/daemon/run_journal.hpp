#pragma once
// A crash-safe journal beside a run's .part file (RUN.h5.journal): one record for the run's
// header, then one per point with its summary, both sample records and the spectrum. A record is
// written whole and synced to disk before RunWriter::add_point returns, before the point goes into
// the HDF5 file, so a kill -9 at any moment (in the middle of an HDF5 write included, which can
// leave the .part unreadable) or a power cut loses no point the daemon counted as stored. Each
// record carries its length and a CRC-32: a record cut short by the kill is recognised and
// ignored. The run recovery (run_recovery.hpp) rebuilds the run's file from it.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "rheovane/daemon/run.hpp"

namespace rheovane::daemon {

class RunJournal {
 public:
  // RUN.h5.part -> RUN.h5.journal
  static std::filesystem::path path_for(const std::filesystem::path& part);

  // Creates (truncates) the journal and writes the run's header record; throws std::runtime_error.
  RunJournal(std::filesystem::path path, const RunRecord& run);
  ~RunJournal();
  RunJournal(const RunJournal&) = delete;
  RunJournal& operator=(const RunJournal&) = delete;

  // One record, written whole and synced (fdatasync) before it returns; throws std::runtime_error.
  void append(const PointResult& point);
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  void write_record(std::uint32_t kind, const std::vector<std::pair<const void*, std::size_t>>& parts);

  std::filesystem::path path_;
  int fd_ = -1;
};

struct JournalContents {
  std::optional<RunRecord> run;    // the header; nullopt when even that is missing or damaged
  std::vector<PointResult> points; // every whole record, in order
  std::size_t ignored_bytes = 0;   // a tail cut short (or damaged): not a whole record
};

// Reads every whole record; never throws for a damaged tail (it is counted in ignored_bytes),
// throws std::runtime_error when the file cannot be read at all or a whole record holds what this
// version does not know (a point status: the message names the file and the value).
JournalContents read_journal(const std::filesystem::path& path);

// CRC-32 (IEEE 802.3, as zlib's crc32), continued from `crc`.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace rheovane::daemon
