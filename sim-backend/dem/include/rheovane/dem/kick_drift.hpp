#pragma once
// The initial integrate's kernel (velocity Verlet's half kick and drift over a range of free grains,
// with the previous step's deferred second half kick first), in a scalar and a 4-lane AVX2 version that
// give the same bits, and the largest displacement and speed it saw. Internal to the DEM engine; in its
// own header so that the lanes can be tested against the scalar loop (tests/dem/kick_drift_test.cpp).
#include <cstddef>

#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem::detail {

// The arrays one thread's initial integrate walks, and its maxima (NaN-sticky through `bad_*`: a
// non-finite displacement or speed turns them into NaN, which is what the watchdogs test for).
struct KickDrift {
  double dt;
  Vec3 g;
  Vec3 *xs, *vs, *fs, *ws, *ts;
  const Vec3* x0;
  const double *im, *ii, *ms;
  double md2 = 0.0, mv2 = 0.0;
};

// Half kick(s), drift, force sums restarted from gravity over grains [b, e); `wide` picks the AVX2
// lanes where the CPU has them. Instantiated for both values of each flag.
template <bool SecondKickFirst, bool Rotation>
void kick_drift(bool wide, KickDrift& k, std::size_t b, std::size_t e);

}  // namespace rheovane::dem::detail
