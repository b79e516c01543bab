// The initial integrate's kernel: see kick_drift.hpp. No FMA anywhere (the 4-lane and the scalar
// loops must give the same bits), and the maxima are NaN-sticky without a branch.
#include "rheovane/dem/kick_drift.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace rheovane::dem::detail {
namespace {

// v after the half kick by s * f, preceded by the previous step's deferred one when it is due.
template <bool SecondKickFirst>
[[gnu::always_inline]] inline Vec3 half_kicks(Vec3 v, double s, const Vec3& f) {
  if constexpr (SecondKickFirst) v += s * f;
  v += s * f;
  return v;
}

// Half kick (after the deferred second one), drift, the force sum restarted from gravity, and the
// largest displacement since the build and speed over [b, e), one grain at a time. The maxima are
// formed without a branch: a maximum is exact in any order (so the 4-lane kernel below finds the same
// one), and a non-finite value reaches them through d2 * 0 (NaN for NaN and infinity), summed and
// tested after the loop.
template <bool SecondKickFirst, bool Rotation>
[[gnu::always_inline]] inline void kick_drift_grains(KickDrift& k, std::size_t b, std::size_t e) {
  const double dt = k.dt;
  const Vec3 g = k.g;
  Vec3* __restrict const xs = k.xs;
  Vec3* __restrict const vs = k.vs;
  Vec3* __restrict const fs = k.fs;
  Vec3* __restrict const ws = k.ws;
  Vec3* __restrict const ts = k.ts;
  const Vec3* __restrict const x0 = k.x0;
  const double* __restrict const im = k.im;
  const double* __restrict const ii = k.ii;
  const double* __restrict const ms = k.ms;
  double md2 = 0.0, mv2 = 0.0, bad_d = 0.0, bad_v = 0.0;
  for (std::size_t i = b; i < e; ++i) {
    const Vec3 vi = half_kicks<SecondKickFirst>(vs[i], 0.5 * dt * im[i], fs[i]);
    vs[i] = vi;
    const Vec3 xi = xs[i] + dt * vi;
    xs[i] = xi;
    fs[i] = ms[i] * g;
    if constexpr (Rotation) {
      ws[i] = half_kicks<SecondKickFirst>(ws[i], 0.5 * dt * ii[i], ts[i]);
      ts[i] = {};
    }
    const double d2 = norm2(xi - x0[i]);
    const double v2 = norm2(vi);
    md2 = d2 > md2 ? d2 : md2;
    mv2 = v2 > mv2 ? v2 : mv2;
    bad_d += d2 * 0.0;
    bad_v += v2 * 0.0;
  }
  k.md2 = std::isnan(bad_d) ? std::numeric_limits<double>::quiet_NaN() : md2;
  k.mv2 = std::isnan(bad_v) ? std::numeric_limits<double>::quiet_NaN() : mv2;
}

#if defined(__x86_64__) && defined(__GNUC__)
// Four grains at a time on the array-of-Vec3 layout: each Vec3 column of four grains is three
// registers of twelve consecutive doubles, so the kicks and the drift are the scalar code's
// multiplications and additions lane by lane (no FMA: the same bits), with each grain's scale spread
// over its three components; the squared displacement and speed are summed per grain as norm2 does,
// (x * x + y * y) + z * z, after a 3x4 transpose. The remainder goes one grain at a time.
struct Lanes4 {
  __m256d r0, r1, r2;  // twelve doubles: four consecutive Vec3
};

[[gnu::target("avx2"), gnu::always_inline]] inline Lanes4 load4(const Vec3* p) {
  const double* d = &p->x;
  return {_mm256_loadu_pd(d), _mm256_loadu_pd(d + 4), _mm256_loadu_pd(d + 8)};
}
[[gnu::target("avx2"), gnu::always_inline]] inline void store4(Vec3* p, const Lanes4& v) {
  double* d = &p->x;
  _mm256_storeu_pd(d, v.r0);
  _mm256_storeu_pd(d + 4, v.r1);
  _mm256_storeu_pd(d + 8, v.r2);
}
// A per-grain value [a0 a1 a2 a3] spread over the components: [a0 a0 a0 a1] [a1 a1 a2 a2] [a2 a3 a3 a3].
[[gnu::target("avx2"), gnu::always_inline]] inline Lanes4 spread4(__m256d a) {
  return {_mm256_permute4x64_pd(a, 0x40), _mm256_permute4x64_pd(a, 0xA5), _mm256_permute4x64_pd(a, 0xFE)};
}
// v + s * f, component by component (the scalar code's Vec3 operator+= and operator*).
[[gnu::target("avx2"), gnu::always_inline]] inline Lanes4 axpy4(const Lanes4& v, const Lanes4& s, const Lanes4& f) {
  return {_mm256_add_pd(v.r0, _mm256_mul_pd(s.r0, f.r0)), _mm256_add_pd(v.r1, _mm256_mul_pd(s.r1, f.r1)),
          _mm256_add_pd(v.r2, _mm256_mul_pd(s.r2, f.r2))};
}
// norm2 of each of the four Vec3: the components transposed into x, y, z registers first.
[[gnu::target("avx2"), gnu::always_inline]] inline __m256d norm2_4(const Lanes4& a) {
  const __m256d m0 = _mm256_blend_pd(a.r0, a.r1, 0xC);          // x0 y0 x2 y2
  const __m256d m1 = _mm256_permute2f128_pd(a.r0, a.r2, 0x21);  // z0 x1 z2 x3
  const __m256d m2 = _mm256_blend_pd(a.r1, a.r2, 0xC);          // y1 z1 y3 z3
  const __m256d x = _mm256_shuffle_pd(m0, m1, 0xA), y = _mm256_shuffle_pd(m0, m2, 0x5),
                z = _mm256_shuffle_pd(m1, m2, 0xA);
  return _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)), _mm256_mul_pd(z, z));
}
// The 4-lane half_kicks.
template <bool SecondKickFirst>
[[gnu::target("avx2"), gnu::always_inline]] inline Lanes4 half_kicks4(Lanes4 v, const Lanes4& s, const Lanes4& f) {
  if constexpr (SecondKickFirst) v = axpy4(v, s, f);
  return axpy4(v, s, f);
}
[[gnu::target("avx2"), gnu::always_inline]] inline double hmax4(__m256d a) {
  alignas(32) double l[4];
  _mm256_store_pd(l, a);
  return std::max(std::max(l[0], l[1]), std::max(l[2], l[3]));
}
[[gnu::target("avx2"), gnu::always_inline]] inline double hsum4(__m256d a) {
  alignas(32) double l[4];
  _mm256_store_pd(l, a);
  return (l[0] + l[1]) + (l[2] + l[3]);
}

template <bool SecondKickFirst, bool Rotation>
[[gnu::target("avx2")]] void kick_drift_avx2(KickDrift& k, std::size_t b, std::size_t e) {
  const __m256d hdt = _mm256_set1_pd(0.5 * k.dt), dt = _mm256_set1_pd(k.dt), zero = _mm256_setzero_pd();
  const Lanes4 g{_mm256_setr_pd(k.g.x, k.g.y, k.g.z, k.g.x), _mm256_setr_pd(k.g.y, k.g.z, k.g.x, k.g.y),
                 _mm256_setr_pd(k.g.z, k.g.x, k.g.y, k.g.z)};
  __m256d md2 = zero, mv2 = zero, bad_d = zero, bad_v = zero;
  std::size_t i = b;
  for (; i + 4 <= e; i += 4) {
    const Lanes4 s = spread4(_mm256_mul_pd(hdt, _mm256_loadu_pd(k.im + i)));
    const Lanes4 v = half_kicks4<SecondKickFirst>(load4(k.vs + i), s, load4(k.fs + i));
    store4(k.vs + i, v);
    const Lanes4 x = axpy4(load4(k.xs + i), {dt, dt, dt}, v);
    store4(k.xs + i, x);
    const Lanes4 m = spread4(_mm256_loadu_pd(k.ms + i));
    store4(k.fs + i, {_mm256_mul_pd(m.r0, g.r0), _mm256_mul_pd(m.r1, g.r1), _mm256_mul_pd(m.r2, g.r2)});
    if constexpr (Rotation) {
      const Lanes4 sr = spread4(_mm256_mul_pd(hdt, _mm256_loadu_pd(k.ii + i)));
      store4(k.ws + i, half_kicks4<SecondKickFirst>(load4(k.ws + i), sr, load4(k.ts + i)));
      store4(k.ts + i, {zero, zero, zero});
    }
    const Lanes4 x0 = load4(k.x0 + i);
    const __m256d d2 = norm2_4({_mm256_sub_pd(x.r0, x0.r0), _mm256_sub_pd(x.r1, x0.r1), _mm256_sub_pd(x.r2, x0.r2)});
    const __m256d v2 = norm2_4(v);
    md2 = _mm256_max_pd(d2, md2);
    mv2 = _mm256_max_pd(v2, mv2);
    bad_d = _mm256_add_pd(bad_d, _mm256_mul_pd(d2, zero));
    bad_v = _mm256_add_pd(bad_v, _mm256_mul_pd(v2, zero));
  }
  kick_drift_grains<SecondKickFirst, Rotation>(k, i, e);  // the remainder
  const double nan = std::numeric_limits<double>::quiet_NaN();
  k.md2 = std::isnan(hsum4(bad_d)) ? nan : std::max(k.md2, hmax4(md2));
  k.mv2 = std::isnan(hsum4(bad_v)) ? nan : std::max(k.mv2, hmax4(mv2));
}
#endif

}  // namespace

template <bool SecondKickFirst, bool Rotation>
void kick_drift(bool wide, KickDrift& k, std::size_t b, std::size_t e) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (wide) return kick_drift_avx2<SecondKickFirst, Rotation>(k, b, e);
#endif
  (void)wide;
  kick_drift_grains<SecondKickFirst, Rotation>(k, b, e);
}

template void kick_drift<false, false>(bool, KickDrift&, std::size_t, std::size_t);
template void kick_drift<false, true>(bool, KickDrift&, std::size_t, std::size_t);
template void kick_drift<true, false>(bool, KickDrift&, std::size_t, std::size_t);
template void kick_drift<true, true>(bool, KickDrift&, std::size_t, std::size_t);

}  // namespace rheovane::dem::detail
