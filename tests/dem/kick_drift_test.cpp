// The initial integrate's kernel, 4 AVX2 lanes against the scalar loop: the same bits for finite grains,
// and a non-finite grain in any lane (or in the scalar remainder) reaches the maxima the watchdogs
// test, as NaN. A lane's NaN must not vanish in the vector maximum (max_pd returns its second operand
// when either is NaN), or a diverged grain would drift on unnoticed until the next neighbour build.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "rheovane/dem/kick_drift.hpp"

using namespace rheovane::dem;
using detail::KickDrift;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

bool cpu_has_avx2() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

// Thirteen grains: three blocks of four lanes and one grain for the scalar remainder.
struct Grains {
  static constexpr std::size_t n = 13;
  std::vector<Vec3> x, v, f, w, t, x0;
  std::vector<double> im, ii, m;
  Grains() {
    for (std::size_t i = 0; i < n; ++i) {
      const double a = 0.1 * static_cast<double>(i + 1);
      x.push_back({a, 2.0 * a, 3.0 - a});
      x0.push_back({a - 0.01, 2.0 * a, 3.0 - a + 0.02 * a});
      v.push_back({0.3 * a, -a, 0.7});
      f.push_back({-a, 0.5 * a, 10.0 * a});
      w.push_back({a, a * a, -a});
      t.push_back({0.2, -0.1 * a, a});
      m.push_back(1.0 + a);
      im.push_back(1.0 / (1.0 + a));
      ii.push_back(10.0 / (1.0 + a));
    }
  }
  KickDrift kernel() {
    return KickDrift{5e-4, {0.0, 0.0, -10.0}, x.data(), v.data(), f.data(), w.data(), t.data(), x0.data(),
                     im.data(), ii.data(), m.data()};
  }
};

// Runs the kernel (both kick variants, with rotation) and returns the maxima it reports.
KickDrift run(Grains& g, bool wide, bool second_kick_first) {
  KickDrift k = g.kernel();
  if (second_kick_first) detail::kick_drift<true, true>(wide, k, 0, Grains::n);
  else detail::kick_drift<false, true>(wide, k, 0, Grains::n);
  return k;
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

}  // namespace

TEST(KickDrift, FourLanesGiveTheScalarLoopsBitsAndMaxima) {
  if (!cpu_has_avx2()) GTEST_SKIP() << "this CPU has no AVX2: only the scalar loop runs here";
  for (const bool second : {false, true}) {
    Grains a, b;
    const KickDrift ka = run(a, false, second), kb = run(b, true, second);
    EXPECT_TRUE(same_bits(a.x, b.x));
    EXPECT_TRUE(same_bits(a.v, b.v));
    EXPECT_TRUE(same_bits(a.w, b.w));
    EXPECT_TRUE(same_bits(a.f, b.f));  // restarted from gravity
    EXPECT_EQ(ka.md2, kb.md2);
    EXPECT_EQ(ka.mv2, kb.mv2);
    EXPECT_GT(ka.md2, 0.0);
    EXPECT_GT(ka.mv2, 0.0);
  }
}

TEST(KickDrift, ANonFiniteGrainInAnyLaneReachesTheMaxima) {
  const std::vector<bool> widths = cpu_has_avx2() ? std::vector<bool>{false, true} : std::vector<bool>{false};
  for (const bool wide : widths) {
    // Every lane of a block (4..7), the first and last grain, and the scalar remainder (12).
    for (const std::size_t bad : {0u, 4u, 5u, 6u, 7u, 11u, 12u}) {
      for (const double poison : {kNaN, kInf}) {
        Grains g;
        g.f[bad].y = poison;  // a force sum gone non-finite (a diverged contact)
        const KickDrift k = run(g, wide, false);
        EXPECT_TRUE(std::isnan(k.mv2)) << "wide " << wide << ", grain " << bad << ", force " << poison;
        EXPECT_TRUE(std::isnan(k.md2)) << "wide " << wide << ", grain " << bad << ", force " << poison;
      }
      Grains g;
      g.x[bad].z = kNaN;  // a position gone non-finite: the displacement bound must see it
      const KickDrift k = run(g, wide, true);
      EXPECT_TRUE(std::isnan(k.md2)) << "wide " << wide << ", grain " << bad;
      EXPECT_FALSE(std::isnan(k.mv2)) << "wide " << wide << ", grain " << bad << ": the velocities are finite";
    }
  }
}
