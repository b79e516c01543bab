// The pieces of the engine's split (issue 14): the atom store's column registry (a spatial sort moves
// every per-atom column with its grain; the memory count sees every column), and samples that walk
// only what their observables need yet report the same values as a full snapshot.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "rheovane/dem/atom_store.hpp"
#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

using namespace rheovane::dem;

namespace {

// Three free grains and one body member, each column holding a value derived from the atom number.
void fill(AtomStore& a, std::size_t walls) {
  const std::size_t n = 4;
  a.n_free = 3;
  for (std::size_t i = 0; i < n; ++i) {
    const double v = static_cast<double>(i);
    a.pos.push_back({v, 0, 0});
    a.vel.push_back({0, v, 0});
    a.force.push_back({0, 0, v});
    a.omega.push_back({v, v, 0});
    a.torque.push_back({0, v, v});
    a.radius.push_back(10 + v);
    a.mass.push_back(20 + v);
    a.inv_mass.push_back(30 + v);
    a.inv_inertia.push_back(40 + v);
    a.meff_mass.push_back(50 + v);
    a.cls.push_back(static_cast<std::uint8_t>(i));
    a.body_of.push_back(static_cast<std::int32_t>(i));
    a.tag.push_back(static_cast<std::uint32_t>(i));
  }
  for (std::size_t w = 0; w < walls; ++w)
    for (std::size_t i = 0; i < n; ++i) a.wall_shear.push_back({static_cast<double>(100 * w + i), 0, 0});
}

}  // namespace

TEST(AtomStore, SortMovesEveryGrainColumnAndLeavesBodyMembers) {
  AtomStore a;
  fill(a, 2);
  const std::vector<std::uint32_t> new_to_old{2, 0, 1};
  a.permute_grains(new_to_old);
  for (std::size_t k = 0; k < 3; ++k) {
    const double old = new_to_old[k];
    EXPECT_EQ(a.pos[k].x, old);
    EXPECT_EQ(a.vel[k].y, old);
    EXPECT_EQ(a.force[k].z, old);
    EXPECT_EQ(a.omega[k].x, old);
    EXPECT_EQ(a.torque[k].z, old);
    EXPECT_EQ(a.radius[k], 10 + old);
    EXPECT_EQ(a.mass[k], 20 + old);
    EXPECT_EQ(a.inv_mass[k], 30 + old);
    EXPECT_EQ(a.inv_inertia[k], 40 + old);
    EXPECT_EQ(a.meff_mass[k], 50 + old);
    EXPECT_EQ(a.cls[k], new_to_old[k]);
    EXPECT_EQ(a.body_of[k], static_cast<std::int32_t>(new_to_old[k]));
    EXPECT_EQ(a.tag[k], new_to_old[k]);
    EXPECT_EQ(a.wall_shear[k].x, old) << "wall 0";
    EXPECT_EQ(a.wall_shear[4 + k].x, 100 + old) << "wall 1";
  }
  // The body member (atom 3) stays where it was in every column and wall block.
  EXPECT_EQ(a.pos[3].x, 3.0);
  EXPECT_EQ(a.tag[3], 3u);
  EXPECT_EQ(a.wall_shear[7].x, 103.0);
}

TEST(AtomStore, BytesCountEveryRegisteredColumn) {
  AtomStore a;
  const std::size_t empty = a.bytes();
  fill(a, 1);
  const std::size_t vec3_columns = 5 + 1;  // pos, vel, force, omega, torque; wall_shear (one wall)
  const std::size_t at_least = 4 * (vec3_columns * sizeof(Vec3) + 5 * sizeof(double) + 1 + 4 + 4);
  EXPECT_GE(a.bytes() - empty, at_least);
  a.pos_at_build.resize(400);
  a.pos_at_inner.resize(400);
  EXPECT_GE(a.bytes() - empty, at_least + 800 * sizeof(Vec3)) << "the rebuilt columns count too";
}

TEST(Snapshot, PartialSnapshotsMatchTheFullOne) {
  toml::table t = toml::parse(R"(
    [dem]
    geometry = "seed_box"
    [box]
    grains = 200
    [drive]
    amplitude = 0.1
    frequency = 3.0
    [run]
    settle_time = 0.2
  )");
  DemScene s = build_dem_scene(t, 5, 1);
  settle_and_start_drive(s);
  s.system->run(300);
  const Snapshot all = s.system->snapshot();
  const Snapshot kin = s.system->snapshot(SnapshotParts::kinetic);
  const Snapshot con = s.system->snapshot(SnapshotParts::contacts);
  const Snapshot none = s.system->snapshot(0);
  EXPECT_GT(all.e_tra_per_grain, 0.0);
  EXPECT_GT(all.coordination, 0.0);
  EXPECT_EQ(kin.e_tra_per_grain, all.e_tra_per_grain);
  EXPECT_EQ(kin.e_rot_per_grain, all.e_rot_per_grain);
  EXPECT_EQ(con.coordination, all.coordination);
  EXPECT_EQ(none.ledger.injected, all.ledger.injected);
  EXPECT_EQ(none.ledger.dissipated_bulk, all.ledger.dissipated_bulk);
  EXPECT_EQ(none.max_overlap, all.max_overlap);
  EXPECT_TRUE(std::isnan(none.ledger.energy)) << "an energy not measured must not look like one";
  EXPECT_EQ(s.system->snapshot(SnapshotParts::energy).ledger.energy, all.ledger.energy);
}

// Walls are checked only against their candidate atoms (rebuilt with the neighbour list, or when the
// wall has moved half the skin): a grain resting on a floor that rises and falls by four skins
// (peak acceleration 0.16 g, so it never leaves the floor) must ride it the whole period.
TEST(WallLists, AGrainRidesAFloorThatMovesFarMoreThanTheSkin) {
  SystemConfig c;
  c.dt = 5e-4;
  c.contacts = make_contact_table(2e5, 2e5, 2e5, 2.0 / 7.0, 50.0, 0.5);
  c.skin = 0.25;
  System sys(c);
  // Starting at the floor's lowest point (phase -pi/2), at rest on it: no velocity jump.
  sys.add_grain({0.0, 0.0, -0.5}, {}, 0.5, 1.0);
  sys.add_wall({WallShape::floor, 0.0, 0.0, 0.0, true, -1, "floor"});
  sys.set_drive(1.0, 0.2, -0.5 * std::numbers::pi);
  sys.finalize();
  double lowest = 1e9, highest = -1e9;
  for (int k = 0; k < 40; ++k) {
    sys.run(250);  // 1/40 of the period
    const double gap = sys.positions()[0].z - sys.wall_z(0);
    lowest = std::min(lowest, sys.wall_z(0));
    highest = std::max(highest, sys.wall_z(0));
    EXPECT_NEAR(gap, 0.5, 0.01) << "at t = " << sys.time() << " the grain has lost the floor";
  }
  EXPECT_GT(highest - lowest, 1.9) << "the floor must have moved about 2 A";
}

// A grain at rest (no gravity) that the floor only reaches at the top of its stroke: the grain never
// moves before, so no neighbour build refreshes the floor's candidates; the floor's own travel must.
TEST(WallLists, ARisingFloorReachesAGrainThatNeverMoved) {
  SystemConfig c;
  c.dt = 5e-4;
  c.gravity = {0.0, 0.0, 0.0};
  c.contacts = make_contact_table(2e5, 2e5, 2e5, 2.0 / 7.0, 50.0, 0.5);
  System sys(c);
  sys.add_grain({0.0, 0.0, 1.4}, {}, 0.5, 1.0);  // its bottom at 0.9; the floor rises to 1.0
  sys.add_wall({WallShape::floor, 0.0, 0.0, 0.0, true, -1, "floor"});
  sys.set_drive(1.0, 0.2, -0.5 * std::numbers::pi);
  sys.finalize();
  sys.run(5000);  // half a period: the floor from its lowest point to its highest
  EXPECT_GT(sys.velocities()[0].z, 0.3) << "the floor passed through the grain";
  EXPECT_GT(sys.positions()[0].z, 1.45);
}
