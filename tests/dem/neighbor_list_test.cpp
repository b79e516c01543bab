// The neighbour list: every pair closer than r_i + r_j + skin (by the minimum image), once, with its
// image, and none of a glued body's own pairs; and the AVX-512 build, which checks a row's candidates
// eight at a time, must give the same list slot for slot as the scalar one (the slot order is the
// force loop's summation order, so the same list means the same bits).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <span>
#include <utility>
#include <vector>

#include "rheovane/dem/neighbor_list.hpp"

using namespace rheovane::dem;

namespace {

constexpr double kSkin = 0.25;

struct Cloud {
  std::vector<Vec3> pos;
  std::vector<double> radius;
  std::vector<std::int32_t> body;
  BoxSpec box;
};

// Grains of radius 0.4-0.6 at random in a box periodic in x and y; some far outside it (whole periods
// away: positions are never wrapped), and every tenth grain glued into bodies of five.
Cloud random_cloud(std::uint32_t seed, std::size_t n) {
  Cloud c;
  c.box = {true, true, 12.0, 7.0};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 p{c.box.lx * u(rng), c.box.ly * u(rng), 10.0 * u(rng)};
    if (k % 7 == 0) p.x += c.box.lx * static_cast<double>(static_cast<int>(k % 5) - 2);
    if (k % 11 == 0) p.y -= c.box.ly * 3.0;
    c.pos.push_back(p);
    c.radius.push_back(0.4 + 0.2 * u(rng));
    c.body.push_back(k % 10 == 0 ? static_cast<std::int32_t>(k / 50) : -1);
  }
  return c;
}

struct Listed {
  std::vector<std::uint32_t> row_start, partner;
  std::vector<std::int16_t> image_x, image_y;
};

Listed build(const Cloud& c, bool avx512, std::size_t parts) {
  NeighborList nl;
  nl.avx512 = avx512;
  nl.prepare(c.pos, c.radius, c.body, c.box, kSkin, false, {});
  std::vector<NeighborList::RowPart> p(parts);
  const std::size_t n = c.pos.size();
  for (std::size_t t = 0; t < parts; ++t) nl.build_rows(n * t / parts, n * (t + 1) / parts, p[t]);
  nl.assemble(p);
  return {nl.row_start, nl.partner, nl.image_x, nl.image_y};
}

bool cpu_has_avx512() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

}  // namespace

TEST(NeighborList, ListsEveryPairWithinReachOnceWithItsImageAndNoGluedPair) {
  const Cloud c = random_cloud(7, 1500);
  const Listed l = build(c, false, 1);
  // The listed pairs, unordered, with the image that makes (x_i - x_j) the minimum image.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> seen;
  for (std::uint32_t i = 0; i + 1 < l.row_start.size(); ++i) {
    for (std::uint32_t s = l.row_start[i]; s < l.row_start[i + 1]; ++s) {
      const std::uint32_t j = l.partner[s];
      ++seen[{std::min(i, j), std::max(i, j)}];
      const double dx = c.pos[i].x - c.pos[j].x + l.image_x[s] * c.box.lx;
      const double dy = c.pos[i].y - c.pos[j].y + l.image_y[s] * c.box.ly;
      EXPECT_LE(std::fabs(dx), 0.5 * c.box.lx) << "pair " << i << "-" << j << ": not the minimum image";
      EXPECT_LE(std::fabs(dy), 0.5 * c.box.ly) << "pair " << i << "-" << j << ": not the minimum image";
    }
  }
  std::size_t expected = 0;
  for (std::uint32_t i = 0; i < c.pos.size(); ++i) {
    for (std::uint32_t j = i + 1; j < c.pos.size(); ++j) {
      double dx = c.pos[i].x - c.pos[j].x, dy = c.pos[i].y - c.pos[j].y;
      const double dz = c.pos[i].z - c.pos[j].z;
      dx -= c.box.lx * std::round(dx / c.box.lx);
      dy -= c.box.ly * std::round(dy / c.box.ly);
      const double reach = c.radius[i] + c.radius[j] + kSkin;
      const bool glued = c.body[i] >= 0 && c.body[i] == c.body[j];
      const bool within = dx * dx + dy * dy + dz * dz < reach * reach && !glued;
      const auto it = seen.find({i, j});
      const int count = it == seen.end() ? 0 : it->second;
      EXPECT_EQ(count, within ? 1 : 0) << "pair " << i << "-" << j << (glued ? " (glued)" : "");
      expected += within ? 1 : 0;
    }
  }
  EXPECT_EQ(l.partner.size(), expected);
  EXPECT_GT(expected, 3 * c.pos.size()) << "a cloud this dense has several neighbours per grain";
}

TEST(NeighborList, TheEightLaneBuildGivesTheScalarListSlotForSlot) {
  if (!cpu_has_avx512()) GTEST_SKIP() << "this CPU has no AVX-512 F and VL";
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    for (std::size_t n : {5u, 333u, 2000u}) {
      const Cloud c = random_cloud(seed, n);
      for (std::size_t parts : {1u, 3u}) {
        const Listed scalar = build(c, false, parts), wide = build(c, true, parts);
        EXPECT_EQ(wide.row_start, scalar.row_start) << "seed " << seed << ", " << n << " grains, " << parts << " parts";
        EXPECT_EQ(wide.partner, scalar.partner) << "seed " << seed << ", " << n << " grains, " << parts << " parts";
        EXPECT_EQ(wide.image_x, scalar.image_x) << "seed " << seed << ", " << n << " grains, " << parts << " parts";
        EXPECT_EQ(wide.image_y, scalar.image_y) << "seed " << seed << ", " << n << " grains, " << parts << " parts";
      }
    }
  }
}
