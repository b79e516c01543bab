// Rolling resistance (contact.mu_roll): a torque mu_r R* |F_n| against the relative rolling spin. A
// sphere launched along a floor first slips until it rolls (friction), then rolls and decelerates at
// the analytic rate (5/7) mu_r g, comes to rest and stays there without chatter. The same must hold on
// the pair path (a grain rolling over a huge fixed grain) as on the wall path (a floor), and the
// energy ledger must book the resistance's work as dissipated.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <ostream>

#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

constexpr double kG = 10.0, kMuRoll = 0.2, kV0 = 1.4, kDt = 1e-4;
constexpr double kGround = 400.0;  // the fixed grain's radius: its top is nearly flat

enum class Ground { floor_wall, fixed_grain };
void PrintTo(Ground g, std::ostream* os) { *os << (g == Ground::floor_wall ? "a floor" : "a fixed grain"); }

// The least-squares slope and mean of v_x over `steps` steps, read every step: the undamped tangential
// spring (gamma_t = 0, as in the seed) makes v oscillate by about 1 % at its own frequency, so single
// readings would not do.
struct Fit {
  double slope = 0, mean = 0;
};
Fit fit_speed(System& s, int steps) {
  double st = 0, sv = 0, stt = 0, stv = 0;
  for (int k = 0; k < steps; ++k) {
    s.run(1);
    const double t = s.time(), v = s.velocities()[0].x;
    st += t; sv += v; stt += t * t; stv += t * v;
  }
  const double n = steps;
  return {(n * stv - st * sv) / (n * stt - st * st), sv / n};
}

struct Roll {
  double v_early = 0, v_late = 0, slope = 0;  // in the rolling phase
  double v_rest = 0, spin_rest = 0, drift_at_rest = 0;       // after it has stopped
  EnergyLedger ledger{};
  double r_eff = 0.5;  // the contact's effective radius
};

std::unique_ptr<System> make_system(Ground ground, double mu_roll) {
  SystemConfig c = test::isolated_config(2e5, 50.0, kDt);
  c.gravity = {0.0, 0.0, -kG};
  for (ContactParams& p : c.contacts.pair) p.mu_roll = mu_roll;
  c.contacts.wall.mu_roll = mu_roll;
  c.effects.rolling = true;
  auto sys = std::make_unique<System>(c);
  System& s = *sys;
  s.add_grain({0.0, 0.0, 0.5}, {kV0, 0.0, 0.0}, 0.5, 1.0);
  if (ground == Ground::floor_wall) {
    s.add_wall({WallShape::floor, 0.0, 0.0, 0.0, false, -1, "floor"});
  } else {
    Body b;
    b.name = "ground";
    b.offsets = {{0.0, 0.0, 0.0}};
    b.member_radius = kGround;
    b.member_mass = 1e9;
    b.mass = 1e9;
    b.ref = {0.0, 0.0, -kGround};
    b.gravity = false;
    s.add_body(b);
  }
  s.finalize();
  return sys;
}

double speed(const System& s) { return s.velocities()[0].x; }

Roll roll_on(Ground ground) {
  const auto sys = make_system(ground, kMuRoll);
  System& s = *sys;
  Roll r;
  r.r_eff = ground == Ground::floor_wall ? 0.5 : 0.5 * kGround / (0.5 + kGround);
  s.run(2000);  // 0.2 t0: the slip phase (about 0.08 t0) is over
  r.v_early = speed(s);
  r.slope = fit_speed(s, 3000).slope;
  r.v_late = speed(s);
  s.run(7000);  // to 1.2 t0: stopped at about 0.78 t0
  const double x_rest = s.positions()[0].x;
  s.run(3000);
  r.v_rest = std::fabs(speed(s));
  r.spin_rest = std::sqrt(norm2(s.spins()[0]));
  r.drift_at_rest = std::fabs(s.positions()[0].x - x_rest);
  r.ledger = s.snapshot().ledger;
  return r;
}

class RollingResistance : public ::testing::TestWithParam<Ground> {};

TEST_P(RollingResistance, ARollingSphereDeceleratesAtFiveSeventhsMuRollG) {
  const Roll r = roll_on(GetParam());
  // Energy: (m + I/R^2) v dv/dt = -mu_r R* m g (v/R), so dv/dt = -(5/7) mu_r g R*/R.
  const double expected = -(5.0 / 7.0) * kMuRoll * kG * r.r_eff / 0.5;
  EXPECT_NEAR(r.slope, expected, 0.02 * std::fabs(expected));
  // Still rolling at the first reading: 5/7 of the launch speed, less the resistance's toll so far.
  EXPECT_GT(r.v_late, 0.1);
  EXPECT_LT(r.v_early, (5.0 / 7.0) * kV0);
}

TEST_P(RollingResistance, TheSphereComesToRestAndStaysThereWithoutChatter) {
  const Roll r = roll_on(GetParam());
  EXPECT_LT(r.v_rest, 1e-4);
  EXPECT_LT(r.spin_rest, 1e-3);
  EXPECT_LT(r.drift_at_rest, 1e-5);
}

TEST_P(RollingResistance, TheLedgerBooksTheResistancesWorkAsDissipated) {
  const Roll r = roll_on(GetParam());
  const double lost = r.ledger.dissipated_boundary + r.ledger.dissipated_bulk;
  // All of the launch's kinetic energy (0.98) is gone: slip, normal damping and rolling took it.
  EXPECT_GT(lost, 0.9 * 0.5 * kV0 * kV0);
  EXPECT_LT(std::fabs(r.ledger.residual()), 1e-3 * lost);
  // Where it went: a wall's contact counts at the boundary, a fixed grain's in the bulk.
  if (GetParam() == Ground::floor_wall) {
    EXPECT_GT(r.ledger.dissipated_boundary, 0.9 * lost);
  } else {
    EXPECT_GT(r.ledger.dissipated_bulk, 0.9 * lost);
  }
}

INSTANTIATE_TEST_SUITE_P(WallAndPair, RollingResistance, ::testing::Values(Ground::floor_wall, Ground::fixed_grain),
                         [](const auto& info) { return info.param == Ground::floor_wall ? "OnAFloor" : "OnAFixedGrain"; });

// Without the resistance the sphere rolls on at 5/7 of its launch speed: the deceleration above is the
// resistance's, not the contact's damping.
TEST(RollingResistanceOff, ASphereRollsOnWithoutIt) {
  const auto sys = make_system(Ground::floor_wall, 0.0);
  System& s = *sys;
  s.run(2000);
  const Fit f = fit_speed(s, 5000);
  EXPECT_LT(std::fabs(f.slope), 0.01);
  EXPECT_NEAR(f.mean, (5.0 / 7.0) * kV0, 0.01);
}

}  // namespace

namespace {

// A spinning body (one glued grain, free to turn about z) and a grain at rest just touching it along
// x, no gravity: they push apart within a few dozen steps. While they touch, the resistance brakes
// their relative spin, on i and, equal and opposite, on j: a couple, so the total angular momentum
// about z (the body's spin, the grain's spin and orbit) is kept to rounding. Coulomb friction is off
// (mu = 0): the seed's tangential force turns about the radius, not the contact point, so it does not
// keep angular momentum exactly (LAMMPS's gran styles do the same), and the check would not be sharp.
struct Spin {
  double l_before = 0, l_after = 0, body_omega = 0;
};

Spin spin_off_a_body(double mu_roll) {
  SystemConfig c = test::isolated_config(2e5, 50.0, kDt, 0.0);
  for (ContactParams& p : c.contacts.pair) p.mu_roll = mu_roll;
  c.effects.rolling = mu_roll > 0.0;
  System s(c);
  s.add_grain({0.99, 0.0, 0.0}, {0.0, 0.0, 0.0}, 0.5, 1.0);
  Body b;
  b.name = "spinner";
  b.offsets = {{0.0, 0.0, 0.0}};
  b.mass = b.member_mass = 1.0;
  b.inertia_z = 0.1;  // a solid sphere's 0.4 m r^2
  b.free_rotation_z = true;
  b.omega = 10.0;
  b.gravity = false;
  s.add_body(b);
  s.finalize();
  auto l_z = [&s] {
    const Vec3 x = s.positions()[0], v = s.velocities()[0];
    return s.body(0).inertia_z * s.body(0).omega + 0.1 * s.spins()[0].z + (x.x * v.y - x.y * v.x);
  };
  Spin r;
  r.l_before = l_z();
  s.run(400);
  r.l_after = l_z();
  r.body_omega = s.body(0).omega;
  EXPECT_GT(s.positions()[0].x, 1.05) << "the pair should have separated";
  return r;
}

}  // namespace

TEST(RollingResistancePair, KeepsTheAngularMomentumAndBrakesTheRelativeSpin) {
  const Spin with = spin_off_a_body(0.2), without = spin_off_a_body(0.0);
  EXPECT_NEAR(with.l_after, with.l_before, 1e-12 * std::fabs(with.l_before));
  EXPECT_NEAR(without.l_after, without.l_before, 1e-12 * std::fabs(without.l_before));
  EXPECT_EQ(without.body_omega, 10.0);  // nothing else turns it
  EXPECT_LT(with.body_omega, 9.0);
}
