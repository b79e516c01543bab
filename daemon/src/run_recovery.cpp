#include "rheovane/daemon/run_recovery.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <optional>
#include <set>

#include "rheovane/daemon/run_journal.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/guard/protocol.hpp"

namespace rheovane::daemon {
namespace {

namespace fs = std::filesystem;

const std::string no_guard_reason = "daemon ended without closing the run";

struct GuardLine {
  std::string at;
  std::string summary;
};

std::vector<GuardLine> read_guard_lines(const fs::path& report) {
  std::vector<GuardLine> lines;
  std::ifstream in(report);
  std::string text;
  while (std::getline(in, text)) {
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object() || j.value("event", "") != guard::died_event) continue;
    lines.push_back({j.value("at", ""), j.value("summary", "")});
  }
  return lines;
}

// The guard acted after this run started: the first of its lines stamped at or after the start.
// ISO 8601 UTC stamps of one format compare as text.
std::optional<GuardLine> guard_line_for(const std::vector<GuardLine>& lines, const std::string& start_time) {
  for (const auto& l : lines)
    if (!l.at.empty() && l.at >= start_time) return l;
  return std::nullopt;
}

std::string mtime_iso8601(const fs::path& p) {
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  if (ec) return utc_now_iso8601();
  const auto sys = std::chrono::file_clock::to_sys(t);
  const std::time_t tt = std::chrono::system_clock::to_time_t(sys);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// State, reason and end time of an interrupted run.
void close_as_interrupted(RunRecord& run, const std::vector<GuardLine>& guard_lines, const fs::path& last_written) {
  run.state = RunState::interrupted;
  const auto line = guard_line_for(guard_lines, run.start_time);
  run.message = line ? line->summary : no_guard_reason;
  run.end_time = line ? line->at : mtime_iso8601(last_written);
  settle_transitions(run);
}

void remove_quietly(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
}

// The journal holds every point the daemon stored: write the run's file again from it alone.
RecoveredRun from_journal(const fs::path& dir, const std::string& id, const fs::path& journal,
                          const std::vector<GuardLine>& guard_lines) {
  JournalContents c = read_journal(journal);
  if (!c.run) throw std::runtime_error("the journal " + journal.string() + " has no readable header");
  RunRecord run = *c.run;
  if (run.id.empty()) run.id = id;
  const fs::path rebuilding = dir / (id + ".h5.recovering");
  RunWriter writer(rebuilding, dir / (id + ".h5"), run, RunWriter::Journal::none);
  for (const PointResult& p : c.points) {
    writer.add_point(p);
    run.points.push_back(p.summary);
  }
  close_as_interrupted(run, guard_lines, journal);
  if (c.ignored_bytes > 0)
    run.message += "; " + std::to_string(c.ignored_bytes) + " bytes of a point being written at the end were incomplete";
  RecoveredRun r{id, writer.finish(run).string(), run.points.size(), RecoverySource::journal, run.message};
  remove_quietly(dir / (id + ".h5.part"));
  remove_quietly(journal);
  return r;
}

// A .part without a journal (written before journals): finish it in place from its point groups.
RecoveredRun from_part(const fs::path& dir, const std::string& id, const std::vector<GuardLine>& guard_lines) {
  const fs::path part = dir / (id + ".h5.part");
  RunRecord run;
  run.id = id;
  {
    h5::Handle file = h5::open_file_readonly(part.string());
    h5::Handle entry = h5::open_group(file.id(), "entry");
    run.start_time = h5::read_string(entry.id(), "start_time").value_or("");
    if (auto plan = h5::read_string(entry.id(), "plan")) {
      const json p = json::parse(*plan, nullptr, false);
      if (!p.is_discarded()) run.plan = run_header_from_json({{"plan", p}}).plan;
    }
  }
  auto writer = RunWriter::reopen(part, dir / (id + ".h5"));
  run.points = read_point_summaries(writer->points_group());
  close_as_interrupted(run, guard_lines, part);
  return {id, writer->finish(run).string(), run.points.size(), RecoverySource::part_file, run.message};
}

RecoveredRun recover_one(const fs::path& dir, const std::string& id, const std::vector<GuardLine>& guard_lines) {
  const fs::path part = dir / (id + ".h5.part"), journal = dir / (id + ".h5.journal"), done = dir / (id + ".h5");
  if (fs::exists(done)) {
    // Killed between the rename and the journal's removal: the .h5 is complete.
    remove_quietly(part);
    remove_quietly(journal);
    return {id, done.string(), 0, RecoverySource::already_finished, "finished: its left-over journal is removed"};
  }
  if (fs::exists(journal)) {
    if (!read_journal(journal).run) {
      // Killed while the journal's first record was being written: the run had not begun.
      remove_quietly(part);
      remove_quietly(journal);
      return {id, "", 0, RecoverySource::not_begun, "killed while its files were being created: nothing to recover"};
    }
    return from_journal(dir, id, journal, guard_lines);
  }
  return from_part(dir, id, guard_lines);
}

// Run ids with a .part or a journal: "ID.h5.part" and "ID.h5.journal" -> ID.
std::set<std::string> open_run_ids(const fs::path& dir) {
  std::set<std::string> ids;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    for (const std::string suffix : {".h5.part", ".h5.journal"}) {
      if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
        ids.insert(name.substr(0, name.size() - suffix.size()));
    }
  }
  return ids;
}

}  // namespace

std::string_view to_string(RecoverySource s) {
  switch (s) {
    case RecoverySource::journal: return "journal";
    case RecoverySource::part_file: return "part file";
    case RecoverySource::already_finished: return "already finished";
    case RecoverySource::not_begun: return "not begun";
    case RecoverySource::not_recovered: return "not recovered";
  }
  return "not recovered";
}

std::vector<RecoveredRun> recover_interrupted_runs(const fs::path& runs_dir, const fs::path& deadman_report) {
  std::vector<RecoveredRun> out;
  const std::set<std::string> ids = open_run_ids(runs_dir);
  if (ids.empty()) return out;
  const std::vector<GuardLine> guard_lines = read_guard_lines(deadman_report);
  for (const std::string& id : ids) {
    try {
      RecoveredRun r = recover_one(runs_dir, id, guard_lines);
      if (r.source == RecoverySource::already_finished || r.source == RecoverySource::not_begun)
        spdlog::info("run {}: {}", id, r.message);
      else
        spdlog::warn("run {} recovered from its {} as interrupted ({} points): {}", id, to_string(r.source), r.points,
                     r.message);
      out.push_back(std::move(r));
    } catch (const std::exception& e) {
      // Kept under another name: looked at by a person, not tried again at every start.
      for (const std::string suffix : {".h5.part", ".h5.journal"}) {
        const fs::path p = runs_dir / (id + suffix);
        std::error_code ec;
        if (fs::exists(p)) fs::rename(p, runs_dir / (id + suffix + ".damaged"), ec);
      }
      spdlog::error("run {} could not be recovered: {} (its files are kept in {} for inspection)", id, e.what(),
                    runs_dir.string());
      out.push_back({id, "", 0, RecoverySource::not_recovered, std::string("not recovered: ") + e.what()});
    }
  }
  return out;
}

}  // namespace rheovane::daemon
