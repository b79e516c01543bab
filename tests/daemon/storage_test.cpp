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
  run.state = "complete";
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
    run.state = "complete";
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

  h5::Handle f = h5::open_file_readonly(store.path_of(run.id).string());
  h5::Handle g = h5::open_group(f.id(), "entry/points/point_000/dz");
  EXPECT_EQ(h5::read_doubles(g.id(), "value").size(), 100u);
  EXPECT_EQ(h5::read_attr_string(g.id(), "NX_class").value_or(""), "NXlog");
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
