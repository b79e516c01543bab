#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "rheovane/daemon/h5.hpp"
#include "rheovane/daemon/storage.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

std::filesystem::path fresh_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("rheovane-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

RunRecord sample_run(RunStore& store) {
  RunRecord r;
  r.id = store.new_run_id();
  r.plan.amplitude_m = 0.026e-3;
  r.plan.frequencies_hz = {50, 150};
  r.scene = "scenes/surrogate-steel.toml";
  r.rig = "test rig";
  r.requested_by = "127.0.0.1:5555";
  r.requested_via = "http";
  r.start_time = "2026-12-12T08:00:00Z";
  return r;
}

PointResult sample_point(int i, double f, double w) {
  PointResult p;
  p.summary.index = i;
  p.summary.frequency_hz = f;
  p.summary.omega = w;
  p.summary.omega_err = 0.001;
  p.summary.omega_ok = true;
  for (int k = 0; k < 100; ++k) {
    p.theta.t.push_back(k * 0.005);
    p.theta.v.push_back(w * k * 0.005);
    p.theta.valid.push_back(1);
    p.dz.t.push_back(k / 1500.0);
    p.dz.v.push_back(1e-6 * std::sin(k));
    p.dz.valid.push_back(k == 7 ? 0 : 1);
  }
  p.spectrum.frequency_hz = {0, 1, 2};
  p.spectrum.power = {1e-6, 2e-6, 3e-6};
  return p;
}

// A 1-D dataset of bytes, read with the C API (the writer's h5 layer has no reader for them).
std::vector<std::uint8_t> read_bytes(hid_t parent, const std::string& name) {
  h5::Handle d(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.valid()) return {};
  h5::Handle space(H5Dget_space(d.id()), H5Sclose);
  std::vector<std::uint8_t> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.id())));
  if (H5Dread(d.id(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) return {};
  return v;
}

}  // namespace

TEST(Storage, PartialFileUntilFinishedThenRenamed) {
  const auto dir = fresh_dir("rename");
  RunStore store(dir);
  RunRecord run = sample_run(store);
  RunWriter w(dir, run);
  EXPECT_TRUE(std::filesystem::exists(dir / (run.id + ".h5.part")));
  EXPECT_TRUE(store.list().empty()) << "a running sweep's file must not be listed as a run";
  const PointResult p0 = sample_point(0, 50, 0.0), p1 = sample_point(1, 150, 0.12);
  w.add_point(p0);
  w.add_point(p1);
  run.points = {p0.summary, p1.summary};
  run.state = RunState::complete;
  run.end_time = "2026-12-12T08:01:00Z";
  run.transitions.f1_hz = 97.0;
  const auto final_path = w.finish(run);
  EXPECT_FALSE(std::filesystem::exists(dir / (run.id + ".h5.part")));
  EXPECT_TRUE(std::filesystem::exists(final_path));
  std::filesystem::remove_all(dir);
}

TEST(Storage, RoundTripThroughTheStore) {
  const auto dir = fresh_dir("roundtrip");
  RunStore store(dir);
  RunRecord run = sample_run(store);
  {
    RunWriter w(dir, run);
    const PointResult p = sample_point(0, 150, 0.12);
    w.add_point(p);
    run.points = {p.summary};
    run.points[0].regime = "fluidized";
    run.state = RunState::complete;
    run.transitions.f1_hz = 97.5;
    run.f1_theory_hz = 97.7;
    w.finish(run);
  }
  const auto list = store.list();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0]["id"], run.id);
  const auto loaded = store.load(run.id);
  ASSERT_TRUE(loaded);
  EXPECT_EQ((*loaded)["state"], "complete");
  EXPECT_EQ((*loaded)["material"], "steel");
  EXPECT_EQ((*loaded)["requested_by"], "127.0.0.1:5555");
  EXPECT_DOUBLE_EQ((*loaded)["transitions"]["f1_hz"].get<double>(), 97.5);
  EXPECT_TRUE((*loaded)["transitions"]["f2_hz"].is_null()) << "a missing transition reads back as null";
  ASSERT_EQ((*loaded)["points"].size(), 1u);
  EXPECT_EQ((*loaded)["points"][0]["regime"], "fluidized");
  EXPECT_DOUBLE_EQ((*loaded)["points"][0]["omega_rad_s"].get<double>(), 0.12);

  // Every sample back as written: times, values, the valid flags (sample 7 of ΔZ was invalid),
  // and the point's spectrum.
  h5::Handle f = h5::open_file_readonly(store.path_of(run.id).string());
  const PointResult want = sample_point(0, 150, 0.12);
  for (const auto& [name, series] : {std::pair{"dz", &want.dz}, std::pair{"theta", &want.theta}}) {
    h5::Handle g = h5::open_group(f.id(), std::string("entry/points/point_000/") + name);
    EXPECT_EQ(h5::read_attr_string(g.id(), "NX_class").value_or(""), "NXlog") << name;
    EXPECT_EQ(h5::read_doubles(g.id(), "time"), series->t) << name;
    EXPECT_EQ(h5::read_doubles(g.id(), "value"), series->v) << name;
    EXPECT_EQ(read_bytes(g.id(), "valid"), series->valid) << name;
  }
  h5::Handle spectrum = h5::open_group(f.id(), "entry/points/point_000/spectrum");
  EXPECT_EQ(h5::read_doubles(spectrum.id(), "frequency"), want.spectrum.frequency_hz);
  EXPECT_EQ(h5::read_doubles(spectrum.id(), "power"), want.spectrum.power);
  std::filesystem::remove_all(dir);
}

TEST(Storage, UnknownOrHostileIdsAreNotFound) {
  const auto dir = fresh_dir("ids");
  RunStore store(dir);
  EXPECT_FALSE(store.load("nope"));
  EXPECT_FALSE(store.load("../etc/passwd"));
  EXPECT_FALSE(store.load(""));
  std::filesystem::remove_all(dir);
}

TEST(Storage, NewIdsAreUnique) {
  const auto dir = fresh_dir("unique");
  RunStore store(dir);
  EXPECT_NE(store.new_run_id(), store.new_run_id());
  std::filesystem::remove_all(dir);
}

// The statuses and states are enums in the daemon and names on the wire and in the files: every
// value has one name, read back as the same value, and JSON carries the name, not a number.
TEST(RunStatusNames, EveryValueRoundTripsThroughItsNameAndJson) {
  const std::vector<std::pair<PointStatus, std::string>> points{{PointStatus::ok, "ok"},
                                                                {PointStatus::failed, "failed"},
                                                                {PointStatus::aborted, "aborted"},
                                                                {PointStatus::faulted, "faulted"},
                                                                {PointStatus::discarded, "discarded"}};
  for (const auto& [s, name] : points) {
    EXPECT_EQ(to_string(s), name);
    EXPECT_EQ(parse_point_status(name), s);
    EXPECT_EQ(json(s), json(name));
    EXPECT_EQ(json(name).get<PointStatus>(), s);
  }
  const std::vector<std::pair<RunState, std::string>> runs{{RunState::running, "running"},   {RunState::complete, "complete"},
                                                           {RunState::aborted, "aborted"},   {RunState::failed, "failed"},
                                                           {RunState::faulted, "faulted"},   {RunState::interrupted, "interrupted"}};
  for (const auto& [s, name] : runs) {
    EXPECT_EQ(to_string(s), name);
    EXPECT_EQ(parse_run_state(name), s);
    EXPECT_EQ(json(s), json(name));
    EXPECT_EQ(json(name).get<RunState>(), s);
  }
  EXPECT_FALSE(parse_point_status("OK"));
  EXPECT_FALSE(parse_run_state("done"));
  EXPECT_THROW((void)json("done").get<RunState>(), json::exception);
  PointSummary p;
  p.status = PointStatus::discarded;
  EXPECT_EQ(point_summary_json(p)["status"], "discarded");
  EXPECT_EQ(point_record_from_json(point_record_json(p)).status, PointStatus::discarded);
  RunRecord r;
  r.state = RunState::interrupted;
  EXPECT_EQ(run_summary_json(r, false)["state"], "interrupted");
}

TEST(RunStatusNames, AnUnknownNameReadBackSaysWhichAndWhere) {
  try {
    (void)require_point_status("half-done", "run-x.h5: point 3");
    FAIL() << "an unknown status was accepted";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("run-x.h5: point 3"), std::string::npos) << m;
    EXPECT_NE(m.find("'half-done'"), std::string::npos) << m;
    EXPECT_NE(m.find("ok, failed, aborted, faulted, discarded"), std::string::npos) << m;
  }
  PointSummary p;
  p.index = 4;
  json j = point_record_json(p);
  j["status"] = "half-done";
  EXPECT_THROW((void)point_record_from_json(j), std::runtime_error);
}

TEST(Storage, ARunFileWithAnUnknownStateIsListedAsUnreadableNamingTheValueAndTheFile) {
  const auto dir = fresh_dir("unknown-state");
  RunStore store(dir);
  RunRecord run = sample_run(store);
  {
    RunWriter w(dir, run);
    const PointResult p = sample_point(0, 150, 0.12);
    w.add_point(p);
    run.points = {p.summary};
    run.state = RunState::complete;
    w.finish(run);
  }
  const std::string path = store.path_of(run.id).string();
  {
    h5::Handle f = h5::open_file_readwrite(path);
    h5::Handle entry = h5::open_group(f.id(), "entry");
    h5::remove_if_exists(entry.id(), "status");
    h5::write_string(entry.id(), "status", "paused-forever");  // a state this version does not know
  }
  const auto list = store.list();
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0]["state"], "unreadable");
  const std::string message = list[0]["message"];
  EXPECT_NE(message.find("'paused-forever'"), std::string::npos) << message;
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_THROW((void)store.load(run.id), std::runtime_error);
  std::filesystem::remove_all(dir);
}
