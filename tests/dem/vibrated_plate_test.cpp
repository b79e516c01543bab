// A grain resting on a vibrated floor, z = A sin(2 pi f t): it stays in contact for Gamma < 1 and
// detaches above Gamma = 1, at the phase where the plate's deceleration first exceeds g
// (sin phi_d = 1/Gamma, physics-dem.md section 3).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

struct Flight {
  double max_gap = 0.0;          // largest distance of the grain's bottom above the floor
  double detach_phase = -1.0;    // phase (rad, mod 2 pi) of the first loss of contact
};

Flight grain_on_plate(double gamma) {
  const double a = 0.01, g = 10.0;
  const double omega = std::sqrt(gamma * g / a);
  SystemConfig c = test::isolated_config(2e5, 50.0, 1e-4);
  c.gravity = {0.0, 0.0, -g};
  System s(c);
  // At phi = -pi/2 the plate pushes up with A w^2 = Gamma g: start at that equilibrium overlap, so no
  // contact oscillation (damping ratio 0.06) is excited.
  s.add_grain({0.0, 0.0, -a + 0.5 - (1.0 + gamma) * g / 2e5}, {0.0, 0.0, 0.0}, 0.5, 1.0);
  // Plate z = A sin(phi), started at phi = -pi/2 (its lowest point, at rest): no velocity jump.
  s.add_wall({WallShape::floor, 0.0, 0.0, 0.0, true, -1, "plate"});
  s.set_drive(a, omega / (2.0 * std::numbers::pi), -std::numbers::pi / 2.0);
  s.finalize();
  Flight out;
  const int steps = static_cast<int>(4.0 * 2.0 * std::numbers::pi / omega / 1e-4);
  for (int k = 0; k < steps; ++k) {
    s.run(1);
    const double gap = s.positions()[0].z - 0.5 - s.wall_z(0);
    out.max_gap = std::max(out.max_gap, gap);
    if (gap > 0.0 && out.detach_phase < 0.0) {
      out.detach_phase = std::remainder(s.drive().phase(s.time()), 2.0 * std::numbers::pi);
    }
  }
  return out;
}

}  // namespace

TEST(VibratedPlate, GrainStaysOnThePlateBelowGammaOne) {
  const Flight f = grain_on_plate(0.95);
  EXPECT_LE(f.max_gap, 0.0);
  EXPECT_LT(f.detach_phase, 0.0);
}

TEST(VibratedPlate, GrainDetachesAboveGammaOne) {
  const Flight f = grain_on_plate(1.05);
  EXPECT_GT(f.max_gap, 0.0);
}

TEST(VibratedPlate, DetachmentPhaseFollowsOneOverGamma) {
  const double gamma = 2.0;
  const Flight f = grain_on_plate(gamma);
  ASSERT_GT(f.detach_phase, 0.0);
  // Plate z = A sin(phi): acceleration -A w^2 sin(phi) reaches -g at sin(phi) = 1/Gamma, phi in (0, pi/2).
  EXPECT_NEAR(f.detach_phase, std::asin(1.0 / gamma), 0.05);
}
