// Energy: an elastic run (gamma_n = 0) conserves energy within a stated drift, and the ledger of a
// driven, damped, frictional run closes (injected - dissipated = change of energy) within 2%.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

TEST(Energy, ElasticGasOnAFloorKeepsItsEnergy) {
  // 200 grains, kn = 2e5, gamma_n = 0, no friction, gravity, periodic 8 x 8 over a floor.
  SystemConfig c = test::isolated_config(2e5, 0.0, 1e-4);
  c.gravity = {0.0, 0.0, -10.0};
  c.effects.friction = false;
  c.effects.rotations = false;
  c.box = {true, true, 8.0, 8.0};
  System s(c);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int k = 0;
  for (int iz = 0; iz < 4; ++iz)
    for (int iy = 0; iy < 7; ++iy)
      for (int ix = 0; ix < 7 && k < 200; ++ix, ++k)
        s.add_grain({0.6 + ix * 1.1, 0.6 + iy * 1.1, 0.8 + iz * 1.2}, {u(rng), u(rng), u(rng)}, 0.5, 1.0);
  s.add_wall({WallShape::floor, 0.0, 0.0, 0.0, false, -1, "floor"});
  s.finalize();
  const double e0 = s.ledger().energy;
  double worst = 0.0;
  for (int chunk = 0; chunk < 20; ++chunk) {
    s.run(1000);  // 2 t0 in total: hundreds of collisions
    worst = std::max(worst, std::fabs(s.ledger().energy - e0));
  }
  // Stated drift: |E - E0| below 3e-3 of the kinetic scale (N * 1/2 <v^2> ~ 100) at t_c/dt ~ 50,
  // sampled every 0.1 t0 over 2 t0 (velocity Verlet: bounded O(dt^2) error during contacts, no drift).
  const double kinetic_scale = 0.5 * 200.0 * 1.0;
  EXPECT_LT(worst / kinetic_scale, 3e-3) << "worst deviation " << worst;
  EXPECT_LT(std::fabs(s.ledger().energy - e0) / kinetic_scale, 3e-3);
  EXPECT_EQ(s.ledger().dissipated_bulk, 0.0);
}

TEST(Energy, LedgerOfTheDrivenSeedBoxCloses) {
  toml::table t = toml::parse(R"(
    [dem]
    geometry = "seed_box"
    [box]
    grains = 300
    [drive]
    amplitude = 0.1
    frequency = 3.0
    [run]
    settle_time = 0.5
  )");
  DemScene scene = build_dem_scene(t, 3);
  settle_and_start_drive(scene);
  System& s = *scene.system;
  const EnergyLedger before = s.ledger();
  s.run(4000);  // 2 t0 driven
  const EnergyLedger after = s.ledger();
  const double injected = after.injected - before.injected;
  const double dissipated = (after.dissipated_boundary + after.dissipated_bulk) -
                            (before.dissipated_boundary + before.dissipated_bulk);
  const double change = after.energy - before.energy;
  ASSERT_GT(injected, 0.0);
  ASSERT_GT(dissipated, 0.0);
  // Stated tolerance: 2% of the energy turned over (dt = 5e-4, t_c/dt = 9.9).
  EXPECT_LT(std::fabs(change - (injected - dissipated)), 0.02 * (injected + dissipated))
      << "injected " << injected << " dissipated " << dissipated << " change " << change;
}
