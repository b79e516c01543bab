// Head-on collisions: the measured restitution against the analytic formula and against LAMMPS
// (Debian 29Sep2021, gran/hooke/history and fix wall/gran, inputs in lammps/). The integrator uses
// the half-step velocity in the dashpot, as LAMMPS does, so the dt-dependent values must agree to
// round-off. (physics-dem.md quotes 0.9081 / 0.8863 for this case; the LAMMPS run we can repeat
// gives 0.88543 / 0.88183, see lammps/README.md.)
#include <gtest/gtest.h>

#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

double grain_grain_e(double kn, double dt, bool friction = true) {
  SystemConfig c = test::isolated_config(kn, 50.0, dt);
  c.effects.friction = friction;
  System s(c);
  s.add_grain({0.0, 0.0, 0.0}, {0.5, 0.0, 0.0}, 0.5, 1.0);
  s.add_grain({1.05, 0.0, 0.0}, {-0.5, 0.0, 0.0}, 0.5, 1.0);
  s.finalize();
  s.run(static_cast<std::uint64_t>(0.2 / dt));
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

}  // namespace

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
