// The run journal and the recovery of interrupted runs: a kill -9 at any moment, in the middle of
// a write included, loses no point whose write had returned; the recovered run is "interrupted"
// with every such point and the reason the dead-man guard left, and no stray file stays behind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <thread>

#include "rheovane/daemon/run_journal.hpp"
#include "rheovane/daemon/run_recovery.hpp"
#include "rheovane/daemon/storage.hpp"

using namespace rheovane;
using namespace rheovane::daemon;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/rheovane-journal-XXXXXX";
    path = ::mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
};

RunRecord make_run(const std::string& id) {
  RunRecord r;
  r.id = id;
  r.plan.material = "glass";
  r.plan.amplitude_m = 0.05e-3;
  r.plan.frequencies_hz = {40, 60, 80};
  r.scene = "journal test";
  r.rig = "no rig";
  r.requested_by = "127.0.0.1:1";
  r.requested_via = "http";
  r.start_time = "2026-12-16T20:00:00Z";
  return r;
}

PointResult make_point(int index, std::size_t samples) {
  PointResult p;
  p.summary.index = index;
  p.summary.frequency_hz = 40.0 + 20 * index;
  p.summary.omega_ok = true;
  p.summary.omega = 1.5 + index;
  p.summary.omega_err = 0.01;
  p.summary.theta_count = samples;
  p.summary.dz_count = 3 * samples;
  std::mt19937 rng(static_cast<unsigned>(index));
  std::normal_distribution<double> n;
  for (std::size_t i = 0; i < samples; ++i) {
    p.theta.t.push_back(static_cast<double>(i) * 2e-3);
    p.theta.v.push_back(n(rng));
    p.theta.valid.push_back(i % 17 != 0);
  }
  for (std::size_t i = 0; i < 3 * samples; ++i) {
    p.dz.t.push_back(static_cast<double>(i) * 6.7e-4);
    p.dz.v.push_back(n(rng) * 1e-5);
  }
  p.spectrum.frequency_hz = {0.0, 1.0, 2.0};
  p.spectrum.power = {1e-9, 2e-9, 3e-9};
  p.spectrum.segments = 4;
  return p;
}

TEST(RunJournal, RoundTripsTheHeaderAndEveryPoint) {
  TempDir dir;
  const fs::path path = dir.path / "run-a.h5.journal";
  {
    RunJournal j(path, make_run("run-a"));
    for (int i = 0; i < 3; ++i) j.append(make_point(i, 500));
  }
  const JournalContents c = read_journal(path);
  ASSERT_TRUE(c.run);
  EXPECT_EQ(c.run->id, "run-a");
  EXPECT_EQ(c.run->plan.frequencies_hz, (std::vector<double>{40, 60, 80}));
  EXPECT_DOUBLE_EQ(c.run->plan.amplitude_m, 0.05e-3);
  ASSERT_EQ(c.points.size(), 3u);
  EXPECT_EQ(c.ignored_bytes, 0u);
  const PointResult want = make_point(2, 500);
  EXPECT_EQ(c.points[2].theta.v, want.theta.v);
  EXPECT_EQ(c.points[2].theta.valid, want.theta.valid);
  EXPECT_EQ(c.points[2].dz.t, want.dz.t);
  EXPECT_EQ(c.points[2].spectrum.power, want.spectrum.power);
  EXPECT_EQ(c.points[2].spectrum.segments, 4u);
  EXPECT_DOUBLE_EQ(c.points[2].summary.omega, 3.5);
  EXPECT_TRUE(std::isnan(c.points[2].summary.drive_phase_rad));  // NaN survives as NaN
}

TEST(RunJournal, ARecordCutShortOrDamagedIsIgnoredWithTheRecordsAfterIt) {
  TempDir dir;
  const fs::path path = dir.path / "run-b.h5.journal";
  {
    RunJournal j(path, make_run("run-b"));
    for (int i = 0; i < 3; ++i) j.append(make_point(i, 200));
  }
  const auto size = fs::file_size(path);
  fs::resize_file(path, size - 100);  // the kill came in the middle of the last record
  JournalContents c = read_journal(path);
  EXPECT_EQ(c.points.size(), 2u);
  EXPECT_GT(c.ignored_bytes, 0u);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2));
    f.put('\x5a');  // a flipped byte inside the second record: its CRC no longer matches
  }
  c = read_journal(path);
  EXPECT_EQ(c.points.size(), 1u);
}

// The child writes points as fast as it can and reports each index once add_point returned; the
// parent kills it with SIGKILL at a random moment (most often inside a write, which is where the
// child spends its time), then recovers the run.
int kill_writer_once(const fs::path& dir, const std::string& id, int delay_ms, bool& part_alone_complete) {
  int fds[2];
  if (::pipe(fds) != 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    RunWriter w(dir, make_run(id));
    for (int i = 0; i < 10000; ++i) {
      w.add_point(make_point(i, 4000));
      if (::write(fds[1], &i, sizeof i) != sizeof i) ::_exit(2);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  int first = -1;
  if (::read(fds[0], &first, sizeof first) != sizeof first) return -1;  // it is writing
  std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  int last = first, i = 0;
  while (::read(fds[0], &i, sizeof i) == sizeof i) last = i;
  ::close(fds[0]);
  try {
    (void)read_run_file(dir / (id + ".h5.part"), false);
    h5::Handle f = h5::open_file_readonly((dir / (id + ".h5.part")).string());
    h5::Handle points = h5::open_group(h5::open_group(f.id(), "entry").id(), "points");
    part_alone_complete = static_cast<int>(read_point_summaries(points.id()).size()) >= last + 1;
  } catch (const std::exception&) {
    part_alone_complete = false;
  }
  return last;
}

TEST(RunRecovery, KillNineDuringWritesKeepsEveryPointWhoseWriteReturned) {
  TempDir dir;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> delay(0, 120);
  int part_complete = 0;
  constexpr int trials = 20;
  for (int t = 0; t < trials; ++t) {
    const std::string id = "run-kill-" + std::to_string(t);
    bool part_ok = false;
    const int last = kill_writer_once(dir.path, id, delay(rng), part_ok);
    ASSERT_GE(last, 0) << "trial " << t;
    part_complete += part_ok;
    const auto recovered = recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl");
    ASSERT_EQ(recovered.size(), 1u);
    EXPECT_EQ(recovered[0].source, RecoverySource::journal);
    const json run = read_run_file(dir.path / (id + ".h5"), true);
    EXPECT_EQ(run["state"], "interrupted");
    // A kill inside a journal append also says how much of that point was cut off (its write had
    // not returned, so it is not among the points that must be there).
    EXPECT_THAT(run["message"].get<std::string>(), ::testing::StartsWith("daemon ended without closing the run"));
    ASSERT_GE(run["points"].size(), static_cast<std::size_t>(last + 1)) << "trial " << t;
    h5::Handle f = h5::open_file_readonly((dir.path / (id + ".h5")).string());
    h5::Handle points = h5::open_group(h5::open_group(f.id(), "entry").id(), "points");
    for (int i = 0; i <= last; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "point_%03d", i);
      h5::Handle g = h5::open_group(h5::open_group(points.id(), name).id(), "theta");
      EXPECT_EQ(h5::read_doubles(g.id(), "value"), make_point(i, 4000).theta.v) << "trial " << t << " " << name;
    }
    EXPECT_FALSE(fs::exists(dir.path / (id + ".h5.part")));
    EXPECT_FALSE(fs::exists(dir.path / (id + ".h5.journal")));
  }
  std::printf("the .part alone held every completed point in %d of %d kills\n", part_complete, trials);
}

TEST(RunRecovery, APartWithoutJournalIsFinishedInPlaceWithItsPoints) {
  TempDir dir;
  {
    RunWriter w(dir.path, make_run("run-old"));
    w.add_point(make_point(0, 100));
    w.add_point(make_point(1, 100));
  }  // never finished: the daemon died
  fs::remove(dir.path / "run-old.h5.journal");
  const auto recovered = recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl");
  ASSERT_EQ(recovered.size(), 1u);
  EXPECT_EQ(recovered[0].source, RecoverySource::part_file);
  const json run = read_run_file(dir.path / "run-old.h5", true);
  EXPECT_EQ(run["state"], "interrupted");
  ASSERT_EQ(run["points"].size(), 2u);
  EXPECT_DOUBLE_EQ(run["points"][1]["omega_rad_s"].get<double>(), 2.5);
}

TEST(RunRecovery, TheGuardsLineIsTheReasonAndAFinishedRunIsLeftAlone) {
  TempDir dir;
  {
    std::ofstream report(dir.path / "deadman.jsonl");
    report << R"({"at":"2026-12-16T19:00:00Z","event":"daemon_died","summary":"an older death"})" << "\n"
           << "not json\n"
           << R"({"at":"2026-12-16T20:00:05Z","event":"daemon_died","summary":"rheovaned (pid 42) ended; the dead-man guard switched the outputs off"})"
           << "\n";
  }
  {
    RunWriter w(dir.path, make_run("run-guarded"));
    w.add_point(make_point(0, 100));
  }
  RunRecord done = make_run("run-done");
  {
    RunWriter w(dir.path, done);
    w.add_point(make_point(0, 100));
    done.state = RunState::complete;
    done.points.push_back(make_point(0, 100).summary);
    w.finish(done);
  }
  EXPECT_FALSE(fs::exists(dir.path / "run-done.h5.journal"));  // a finished run keeps no journal
  std::ofstream(dir.path / "run-done.h5.journal") << "left over";
  const auto recovered = recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl");
  ASSERT_EQ(recovered.size(), 2u);
  const json run = read_run_file(dir.path / "run-guarded.h5", true);
  EXPECT_EQ(run["state"], "interrupted");
  EXPECT_EQ(run["message"], "rheovaned (pid 42) ended; the dead-man guard switched the outputs off");
  EXPECT_EQ(run["end_time"], "2026-12-16T20:00:05Z");
  EXPECT_EQ(read_run_file(dir.path / "run-done.h5", false)["state"], "complete");
  EXPECT_FALSE(fs::exists(dir.path / "run-done.h5.journal"));
}

TEST(RunRecovery, ARunKilledWhileItsFilesWereCreatedLeavesNothingBehind) {
  TempDir dir;
  { RunJournal j(dir.path / "run-new.h5.journal", make_run("run-new")); }
  fs::resize_file(dir.path / "run-new.h5.journal", 10);  // its first record cut short
  std::ofstream(dir.path / "run-new.h5.part") << "half an HDF5 superblock";
  const auto recovered = recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl");
  ASSERT_EQ(recovered.size(), 1u);
  EXPECT_EQ(recovered[0].source, RecoverySource::not_begun);
  EXPECT_TRUE(fs::is_empty(dir.path));
}

TEST(RunRecovery, AnUnreadableRunIsKeptForInspection) {
  TempDir dir;
  std::ofstream(dir.path / "run-bad.h5.part") << "not an HDF5 file";
  const auto recovered = recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl");
  ASSERT_EQ(recovered.size(), 1u);
  EXPECT_TRUE(recovered[0].file.empty());
  EXPECT_NE(recovered[0].message.find("not recovered"), std::string::npos) << recovered[0].message;
  EXPECT_TRUE(fs::exists(dir.path / "run-bad.h5.part.damaged"));
  EXPECT_TRUE(recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl").empty());  // not tried at every start
}

}  // namespace

// A journal record that is whole (its CRC holds) but carries a point status this version does not
// know is no tail cut short: the recovery says which value in which file, and keeps the run's
// files for inspection instead of guessing a status for the point.
TEST(RunRecovery, APointStatusThisVersionDoesNotKnowIsReportedAndTheRunKept) {
  TempDir dir;
  {
    RunWriter w(dir.path, make_run("run-future"));
    w.add_point(make_point(0, 100));
  }  // never finished: the daemon died
  const fs::path journal = dir.path / "run-future.h5.journal";
  std::string bytes;
  {
    std::ifstream in(journal, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // The second record is the point: rewrite its status (same length) and its CRC.
  std::uint64_t header_size = 0;
  std::memcpy(&header_size, bytes.data() + 8, 8);
  const std::size_t point_at = 20 + header_size;
  std::uint64_t point_size = 0;
  std::memcpy(&point_size, bytes.data() + point_at + 8, 8);
  const std::size_t status_at = bytes.find(R"("status":"ok")", point_at);
  ASSERT_NE(status_at, std::string::npos);
  bytes.replace(status_at, 13, R"("status":"zz")");
  const std::uint32_t crc = crc32(bytes.data() + point_at + 20, point_size);
  std::memcpy(bytes.data() + point_at + 16, &crc, 4);
  std::ofstream(journal, std::ios::binary | std::ios::trunc) << bytes;

  const auto recovered = recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl");
  ASSERT_EQ(recovered.size(), 1u);
  EXPECT_EQ(recovered[0].source, RecoverySource::not_recovered);
  EXPECT_TRUE(recovered[0].file.empty());
  const std::string& m = recovered[0].message;
  EXPECT_NE(m.find("unknown point status 'zz'"), std::string::npos) << m;
  EXPECT_NE(m.find(journal.string()), std::string::npos) << m;
  EXPECT_TRUE(fs::exists(dir.path / "run-future.h5.journal.damaged"));
  EXPECT_TRUE(fs::exists(dir.path / "run-future.h5.part.damaged"));
  EXPECT_FALSE(fs::exists(dir.path / "run-future.h5"));
  EXPECT_TRUE(recover_interrupted_runs(dir.path, dir.path / "deadman.jsonl").empty());  // not tried at every start
}
