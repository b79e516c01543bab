// A contact batch holds a fixed number of entries (ContactBatch::kCapacity), and a row of the pair
// list longer than that is evaluated in parts. Only extreme size ratios make such a row: here one
// grain of radius 8 with 600 grains of radius 0.5 resting into its surface, none touching another
// (1.07 d apart at the closest).
// Every contact must still act once, on both grains: each small grain gets the same push out of the
// big one, and the total momentum stays what it was.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <vector>

#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

constexpr double kDt = 5e-4;
constexpr double kBigRadius = 8.0, kSmallRadius = 0.5, kOverlap = 0.01;
constexpr std::size_t kSmall = 600;

Vec3 momentum(const System& s, const std::vector<double>& mass_by_tag) {
  Vec3 p{};
  const auto tags = s.tags();
  for (std::size_t i = 0; i < tags.size(); ++i) p += mass_by_tag[tags[i]] * s.velocities()[i];
  return p;
}

}  // namespace

TEST(LongRow, EveryContactOfARowLongerThanABatchActsOnceOnBothGrains) {
  System s(test::isolated_config(2e5, 50.0, kDt));
  std::vector<double> mass{1000.0};
  s.add_grain({0.0, 0.0, 0.0}, {}, kBigRadius, mass[0]);
  // A Fibonacci sphere: 600 points at least 1.07 d apart on the big grain's surface, each small grain moving
  // along it (so the tangential springs load), its own way.
  const double r = kBigRadius + kSmallRadius - kOverlap, golden = M_PI * (3.0 - std::sqrt(5.0));
  std::vector<Vec3> normal;
  for (std::size_t k = 0; k < kSmall; ++k) {
    const double z = 1.0 - 2.0 * (static_cast<double>(k) + 0.5) / kSmall, rho = std::sqrt(1.0 - z * z);
    const double phi = golden * static_cast<double>(k);
    const Vec3 n{rho * std::cos(phi), rho * std::sin(phi), z};
    const Vec3 t = cross(n, {0.3, 0.5, 0.8});
    normal.push_back(n);
    s.add_grain(r * n, 0.3 * std::cos(phi) * t, kSmallRadius, 1.0);
    mass.push_back(1.0);
  }
  s.finalize();
  const Vec3 p0 = momentum(s, mass);
  std::vector<double> vn0(kSmall + 1, 0.0);
  for (std::size_t i = 0; i < s.tags().size(); ++i) {
    const std::uint32_t tag = s.tags()[i];
    if (tag > 0) vn0[tag] = dot(s.velocities()[i], normal[tag - 1]);
  }
  s.run(4);
  ASSERT_GT(s.longest_inner_row(), detail::ContactBatch::kCapacity)
      << "the big grain's row must be longer than a batch, or this test checks nothing";
  // Each small grain was pushed out once: the same change of normal speed for all, to round-off (the
  // big grain barely moves, and friction acts across the normal).
  std::vector<double> dvn(kSmall + 1, 0.0);
  for (std::size_t i = 0; i < s.tags().size(); ++i) {
    const std::uint32_t tag = s.tags()[i];
    if (tag > 0) dvn[tag] = dot(s.velocities()[i], normal[tag - 1]) - vn0[tag];
  }
  const double expected = dvn[1];
  EXPECT_GT(expected, 0.0);
  std::size_t off = 0;
  for (std::size_t k = 1; k <= kSmall; ++k) {
    if (std::fabs(dvn[k] - expected) > 1e-3 * expected && off++ < 3) {
      ADD_FAILURE() << "small grain " << k << ": normal speed changed by " << dvn[k] << ", the others by " << expected;
    }
  }
  EXPECT_EQ(off, 0u);
  // Each contact acted on the big grain too, once: the total momentum is unchanged to round-off of
  // 600 contact impulses of about 1 m d/t0 each per step.
  const Vec3 p = momentum(s, mass);
  EXPECT_NEAR(p.x, p0.x, 1e-9);
  EXPECT_NEAR(p.y, p0.y, 1e-9);
  EXPECT_NEAR(p.z, p0.z, 1e-9);
}
