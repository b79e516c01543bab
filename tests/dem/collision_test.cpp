// Head-on collisions: the measured restitution against the analytic formula and against LAMMPS
// (Debian 29Sep2021, gran/hooke/history and fix wall/gran, inputs in lammps/). The integrator uses
// the half-step velocity in the dashpot, as LAMMPS does, so the dt-dependent values must agree to
// round-off. At coarse dt the measured e also depends on where the first touch falls between two
// steps (the contact time is quantised to dt): physics-dem.md's 0.9081 (dt = 5e-4) and 0.8863
// (dt = 1e-4) are the top of that band, reached when the grains touch just after a step; the LAMMPS
// inputs in lammps/ start 0.05 apart, a whole number of steps, and give 0.88543 / 0.88183.
// Every LAMMPS value below comes from lammps/logs/ (lammps/regenerate.py; the ctest
// dem_lammps_reference_values checks that the typed values equal the logs).
#include <gtest/gtest.h>

#include <algorithm>

#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

double grain_grain_e(double kn, double dt, bool friction = true, double gap = 0.05) {
  SystemConfig c = test::isolated_config(kn, 50.0, dt);
  c.effects.friction = friction;
  System s(c);
  s.add_grain({0.0, 0.0, 0.0}, {0.5, 0.0, 0.0}, 0.5, 1.0);
  s.add_grain({1.0 + gap, 0.0, 0.0}, {-0.5, 0.0, 0.0}, 0.5, 1.0);
  s.finalize();
  s.run(static_cast<std::uint64_t>((gap + 0.15) / dt));
  const auto v = s.velocities();
  return (v[1].x - v[0].x) / 1.0;
}

double grain_wall_e(double kn, double dt) {
  SystemConfig c = test::isolated_config(kn, 50.0, dt);
  System s(c);
  s.add_grain({0.0, 0.0, 0.55}, {0.0, 0.0, -1.0}, 0.5, 1.0);
  s.add_wall({WallShape::floor, 0.0, 0.0, 0.0, false, -1, "floor"});
  s.finalize();
  s.run(static_cast<std::uint64_t>(0.2 / dt));
  return s.velocities()[0].z;
}

struct Band {
  double lo = 1.0, hi = 0.0;
};

// e over first touches spread across one step (relative speed 1: adding dt to the gap delays the
// touch by one step). Phase 0+ (the touch just after a step) gives the top of the band.
double touch_at_phase(double kn, double dt, double phase) { return grain_grain_e(kn, dt, true, 0.002 + dt * phase); }

Band phase_band(double kn, double dt, int phases = 50) {
  Band b;
  for (int k = 0; k < phases; ++k) {
    const double e = touch_at_phase(kn, dt, k == 0 ? 1e-6 : static_cast<double>(k) / phases);
    b.lo = std::min(b.lo, e);
    b.hi = std::max(b.hi, e);
  }
  return b;
}

}  // namespace

TEST(Collision, GrainGrainBandOverTheTouchPhaseReachesTheReferenceValues) {
  // physics-dem.md's dt-dependent oracle (LAMMPS and its emulation, 0.90811/0.90814 and 0.88626/0.88627).
  const Band coarse = phase_band(2e5, 5e-4), fine = phase_band(2e5, 1e-4);
  EXPECT_NEAR(coarse.hi, 0.9081, 1e-4);
  EXPECT_NEAR(fine.hi, 0.8863, 1e-4);
  EXPECT_NEAR(touch_at_phase(2e5, 5e-4, 1e-6), 0.90814, 2e-5);
  EXPECT_NEAR(touch_at_phase(2e5, 1e-4, 1e-6), 0.88627, 2e-5);
  // The analytic value lies inside the band, and the band narrows roughly as dt.
  const double analytic = restitution_of(2e5, 50.0, 0.5);  // 0.88313
  EXPECT_LT(coarse.lo, analytic);
  EXPECT_GT(coarse.hi, analytic);
  EXPECT_LT(fine.lo, analytic);
  EXPECT_GT(fine.hi, analytic);
  EXPECT_LT(fine.hi - fine.lo, 0.3 * (coarse.hi - coarse.lo));
  // Softer contact (t_c/dt ~ 32): 0.68017 at dt = 5e-4, 0.67324 at 1e-4.
  EXPECT_NEAR(phase_band(2e4, 5e-4).hi, 0.68017, 5e-5);
  EXPECT_NEAR(phase_band(2e4, 1e-4).hi, 0.67324, 5e-5);
}

TEST(Collision, GrainGrainMatchesLammpsAtTheSeedTimestep) {
  EXPECT_NEAR(grain_grain_e(2e5, 5e-4), 0.885432436885242, 1e-9);
  EXPECT_NEAR(grain_grain_e(2e5, 1e-4), 0.881834309992104, 1e-9);
}

TEST(Collision, GrainGrainSofterContactMatchesLammps) {
  EXPECT_NEAR(grain_grain_e(2e4, 5e-4), 0.663164801634989, 1e-9);
  EXPECT_NEAR(grain_grain_e(2e4, 1e-4), 0.669869959944536, 1e-9);
}

TEST(Collision, GrainWallMatchesLammpsWallGran) {
  EXPECT_NEAR(grain_wall_e(2e5, 5e-4), 0.85953020019841, 1e-9);
  EXPECT_NEAR(grain_wall_e(2e5, 1e-4), 0.839808857629381, 1e-9);
}

TEST(Collision, GrainGrainTouchJustAfterAStepMatchesLammps) {
  // The top of the touch-phase band, from LAMMPS itself (lammps/logs/gg_*_phase1e-6.log).
  EXPECT_NEAR(touch_at_phase(2e5, 5e-4, 1e-6), 0.908135756605257, 1e-9);
  EXPECT_NEAR(touch_at_phase(2e5, 1e-4, 1e-6), 0.886265635908432, 1e-9);
  EXPECT_NEAR(touch_at_phase(2e4, 5e-4, 1e-6), 0.680169024204465, 1e-9);
  EXPECT_NEAR(touch_at_phase(2e4, 1e-4, 1e-6), 0.673236140614599, 1e-9);
}

TEST(Collision, FineTimestepMatchesLammps) {
  EXPECT_NEAR(grain_grain_e(2e5, 1e-5), 0.882703087349999, 1e-9);
  EXPECT_NEAR(grain_wall_e(2e5, 1e-5), 0.838896392481478, 1e-9);
}

TEST(Collision, GrainGrainConvergesToTheAnalyticFormula) {
  // Bias ~ +0.24 dt/t_c (physics-dem.md): at t_c/dt ~ 500 it is below 1e-3.
  const double analytic = restitution_of(2e5, 50.0, 0.5);
  EXPECT_NEAR(grain_grain_e(2e5, 1e-5), analytic, 1e-3);
  EXPECT_NEAR(grain_grain_e(2e5, 1e-5, false), analytic, 1e-3);
}

TEST(Collision, GrainWallUsesTheGrainMassAndConverges) {
  const double analytic = restitution_of(2e5, 50.0, 1.0);  // 0.8387
  EXPECT_NEAR(analytic, 0.8387, 1e-4);
  EXPECT_NEAR(grain_wall_e(2e5, 1e-5), analytic, 1e-3);
  // At the seed's dt the bias has the same sign and size as for grain-grain contacts.
  const double coarse = grain_wall_e(2e5, 5e-4);
  EXPECT_GT(coarse, analytic);
  EXPECT_LT(coarse - analytic, 0.03);
}

TEST(Collision, HeadOnCollisionMakesNoSpinOrSideways) {
  SystemConfig c = test::isolated_config(2e5, 50.0, 1e-4);
  System s(c);
  s.add_grain({0.0, 0.0, 0.0}, {0.5, 0.0, 0.0}, 0.5, 1.0);
  s.add_grain({1.05, 0.0, 0.0}, {-0.5, 0.0, 0.0}, 0.5, 1.0);
  s.finalize();
  s.run(2000);
  EXPECT_EQ(s.spins()[0].z, 0.0);
  EXPECT_EQ(s.velocities()[0].y, 0.0);
  EXPECT_NEAR(s.velocities()[0].x + s.velocities()[1].x, 0.0, 1e-12);  // momentum
}
