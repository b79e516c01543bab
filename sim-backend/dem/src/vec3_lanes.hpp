#pragma once
// Four Vec3s picked by index, as x, y and z lanes, for the AVX-512 kernels of the inner list and the
// gather. Each Vec3 loads whole (three of four doubles, masked: the fourth would read past the last
// one) and the four are transposed, two unpacks and one 128-bit permute per component: on Zen 4
// several times cheaper than the gather instructions (4.5 ns for eight doubles). Internal header.
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem::detail {

// x, y and z of p[a[0]] .. p[a[3]].
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline void load_xyz4(const Vec3* p, const std::uint32_t* a,
                                                                             __m256d& X, __m256d& Y, __m256d& Z) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "a Vec3 is three consecutive doubles");
  const double* const d = &p->x;
  const __m256d r0 = _mm256_maskz_loadu_pd(7, d + 3 * std::size_t{a[0]});
  const __m256d r1 = _mm256_maskz_loadu_pd(7, d + 3 * std::size_t{a[1]});
  const __m256d r2 = _mm256_maskz_loadu_pd(7, d + 3 * std::size_t{a[2]});
  const __m256d r3 = _mm256_maskz_loadu_pd(7, d + 3 * std::size_t{a[3]});
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1);  // x0 x1 z0 z1
  const __m256d t1 = _mm256_unpackhi_pd(r0, r1);  // y0 y1 -  -
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3);  // x2 x3 z2 z3
  const __m256d t3 = _mm256_unpackhi_pd(r2, r3);  // y2 y3 -  -
  X = _mm256_permute2f128_pd(t0, t2, 0x20);
  Y = _mm256_permute2f128_pd(t1, t3, 0x20);
  Z = _mm256_permute2f128_pd(t0, t2, 0x31);
}

// Four rows of four doubles (row l at p + 4 off[l]) as four columns.
[[gnu::target("avx512f,avx512vl"), gnu::always_inline]] inline void transpose4(const double* p, const std::size_t* off,
                                                                              __m256d (&c)[4]) {
  const __m256d r0 = _mm256_loadu_pd(p + 4 * off[0]), r1 = _mm256_loadu_pd(p + 4 * off[1]);
  const __m256d r2 = _mm256_loadu_pd(p + 4 * off[2]), r3 = _mm256_loadu_pd(p + 4 * off[3]);
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
  c[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  c[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  c[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  c[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

}  // namespace rheovane::dem::detail
#endif
