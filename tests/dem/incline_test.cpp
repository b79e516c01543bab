// Coulomb friction: a block of glued grains on an inclined floor (gravity tilted by theta) sticks for
// tan(theta) < mu and slides above, with the sliding acceleration g (sin - mu cos).
#include <gtest/gtest.h>

#include <cmath>

#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

struct Slide {
  double displacement;
  double acceleration;
};

Slide block_on_incline(double tan_theta, double mu) {
  const double theta = std::atan(tan_theta);
  SystemConfig c = test::isolated_config(2e5, 50.0, 1e-4, mu);
  c.gravity = {10.0 * std::sin(theta), 0.0, -10.0 * std::cos(theta)};
  System s(c);
  Body block;
  block.name = "block";
  block.offsets = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.5, 0.7}};
  block.ref = {0.0, 0.0, 0.5};
  block.mass = 5.0;
  block.free_translation = {true, false, true};  // slides in x, presses in z; no tipping
  s.add_body(block);
  s.add_wall({WallShape::floor, 0.0, 0.0, 0.0, false, -1, "incline"});
  s.finalize();
  s.run(5000);  // 0.5 t0: settle on the floor and build up the tangential springs
  const double x1 = s.body(0).ref.x, v1 = s.body(0).vel.x, t1 = s.time();
  s.run(5000);
  const double x2 = s.body(0).ref.x, v2 = s.body(0).vel.x, t2 = s.time();
  return {x2 - x1, (v2 - v1) / (t2 - t1)};
}

}  // namespace

TEST(Incline, BlockSticksBelowTheFrictionAngle) {
  const Slide s = block_on_incline(0.4, 0.5);
  EXPECT_LT(std::fabs(s.displacement), 1e-3);
  EXPECT_LT(std::fabs(s.acceleration), 1e-2);
}

TEST(Incline, BlockSlidesAboveTheFrictionAngleWithTheCoulombAcceleration) {
  const double tan_theta = 0.6, mu = 0.5;
  const double theta = std::atan(tan_theta);
  const double expected = 10.0 * (std::sin(theta) - mu * std::cos(theta));
  const Slide s = block_on_incline(tan_theta, mu);
  EXPECT_GT(s.displacement, 0.1);
  EXPECT_NEAR(s.acceleration, expected, 0.03 * expected);
}
