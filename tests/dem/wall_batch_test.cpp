// Grain-wall contacts go through the pair loop's batch: gathered, evaluated 2, 4 or 8 lanes wide in
// chunks, scattered in candidate order. A grain's contact with a wall must not depend on how many
// other grains share its batch, its chunk or its lanes: each grain of a crowded container (more
// contacts per wall than one chunk holds, contacts that form and break, a driven floor) must follow
// bit for bit the trajectory it has alone with the same walls, at every lane width.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <vector>

#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

constexpr double kDt = 5e-4;
constexpr std::uint64_t kSteps = 600;
constexpr double kCylinder = 30.0, kCeiling = 6.0;

struct Start {
  Vec3 pos, vel;  // grains start without spin; friction at the walls spins them up
};

// Grains 2.5 d apart, so that none ever touches another: 110 resting just into the floor, 40 just
// under the ceiling, 40 just inside the cylinder. Each has its own velocity and spin; about a third
// move away from their wall, so their contacts break within the run and the history is zeroed.
std::vector<Start> crowd() {
  std::vector<Start> s;
  auto kinematics = [](std::size_t k, double away) {
    const double a = 0.37 * static_cast<double>(k);
    const Vec3 side{0.4 * std::cos(a), 0.4 * std::sin(a), 0.0};
    const double normal = k % 3 == 0 ? away : -0.3 * away;
    return std::pair{side, normal};
  };
  for (int ix = -6; ix <= 6 && s.size() < 110; ++ix) {
    for (int iy = -6; iy <= 6 && s.size() < 110; ++iy) {
      const std::size_t k = s.size();
      const auto [side, vn] = kinematics(k, 0.8);
      s.push_back({{2.5 * ix, 2.5 * iy, 0.49}, {side.x, side.y, vn}});
    }
  }
  for (int k = 0; k < 40; ++k) {
    const auto [side, vn] = kinematics(s.size(), -0.8);
    s.push_back({{2.5 * (k % 8) - 9.0, 2.5 * (k / 8) - 5.0, kCeiling - 0.49}, {side.x, side.y, vn}});
  }
  for (int k = 0; k < 40; ++k) {
    const double phi = 2.0 * M_PI * k / 40.0, r = kCylinder - 0.49;
    const auto [side, vn] = kinematics(s.size(), 0.8);
    const Vec3 out{std::cos(phi), std::sin(phi), 0.0};
    s.push_back({{r * out.x, r * out.y, 3.0}, {vn * out.x - side.y * out.y, vn * out.y + side.y * out.x, side.x}});
  }
  return s;
}

struct Outcome {
  std::vector<Vec3> pos, vel, spin;  // by tag
  double diss_boundary = 0.0;
};

Outcome run_container(const std::vector<Start>& grains, SimdLevel simd) {
  SystemConfig c = test::isolated_config(2e5, 50.0, kDt);
  c.simd = simd;
  System s(c);
  for (const Start& g : grains) s.add_grain(g.pos, g.vel, 0.5, 1.0);
  s.add_wall({WallShape::floor, 0.0, 0.0, 0.0, true, -1, "floor"});
  s.add_wall({WallShape::ceiling, kCeiling, 0.0, 0.0, false, -1, "ceiling"});
  s.add_wall({WallShape::cylinder, 0.0, kCylinder, 0.0, false, -1, "cylinder"});
  s.set_drive(0.02, 3.0, 0.0);
  s.finalize();
  s.run(kSteps);
  Outcome r;
  const auto tags = s.tags();
  r.pos.resize(tags.size());
  r.vel.resize(tags.size());
  r.spin.resize(tags.size());
  for (std::size_t i = 0; i < tags.size(); ++i) {
    r.pos[tags[i]] = s.positions()[i];
    r.vel[tags[i]] = s.velocities()[i];
    r.spin[tags[i]] = s.spins()[i];
  }
  r.diss_boundary = s.ledger().dissipated_boundary;
  return r;
}

bool same_bits(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

}  // namespace

TEST(WallBatch, EveryGrainOfACrowdMovesAsItDoesAloneAtEveryLaneWidth) {
  const std::vector<Start> grains = crowd();
  ASSERT_GT(grains.size(), 2 * 64u) << "the floor alone must hold more contacts than one chunk";
  std::vector<Outcome> alone;
  double diss_alone = 0.0;
  for (const Start& g : grains) {
    alone.push_back(run_container({g}, SimdLevel::baseline));
    diss_alone += alone.back().diss_boundary;
  }
  // Something happened at the walls: grains bounced off them, and energy was lost there.
  std::size_t left = 0;
  for (std::size_t k = 0; k < grains.size(); ++k) left += std::fabs(alone[k].vel[0].z - grains[k].vel.z) > 0.1 ? 1 : 0;
  EXPECT_GT(left, grains.size() / 4);
  EXPECT_GT(diss_alone, 0.0);
  for (SimdLevel simd : {SimdLevel::baseline, SimdLevel::avx2, SimdLevel::avx512}) {
    const Outcome crowded = run_container(grains, simd);
    std::size_t differ = 0;
    for (std::size_t k = 0; k < grains.size(); ++k) {
      const bool same = same_bits(crowded.pos[k], alone[k].pos[0]) && same_bits(crowded.vel[k], alone[k].vel[0]) &&
                        same_bits(crowded.spin[k], alone[k].spin[0]);
      if (!same && differ++ < 3) {
        ADD_FAILURE() << "lanes " << static_cast<int>(simd) << ": grain " << k << " at z " << crowded.pos[k].z
                      << " (alone " << alone[k].pos[0].z << "), vz " << crowded.vel[k].z << " (alone "
                      << alone[k].vel[0].z << ")";
      }
    }
    EXPECT_EQ(differ, 0u) << "lanes " << static_cast<int>(simd);
    // The ledger's sum over the walls' contacts is the crowd's sum of the lone grains' (to round-off:
    // it is summed in another order).
    EXPECT_NEAR(crowded.diss_boundary, diss_alone, 1e-12 * diss_alone + 1e-15) << "lanes " << static_cast<int>(simd);
  }
}
