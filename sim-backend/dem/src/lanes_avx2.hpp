#pragma once
// AVX2 helpers shared by the 4-lane filter loops (the inner-list scan and build, the neighbour rows):
// storing the kept lanes of a 4-wide vector contiguously, the kept lanes given as a 4-bit mask. Each
// store writes all four lanes (the ones past the kept are scratch), so its target holds 4 spare
// entries. Internal header; only x86-64 with GCC or Clang.
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

#include <cstdint>

namespace rheovane::dem::detail {

// Byte shuffles that move the kept lanes of four 32-bit values to the front, one per 4-bit mask.
struct CompressTable {
  alignas(16) std::uint8_t control[16][16];
  constexpr CompressTable() : control{} {
    for (int m = 0; m < 16; ++m) {
      int out = 0;
      for (int lane = 0; lane < 4; ++lane) {
        if (!(m & (1 << lane))) continue;
        for (int b = 0; b < 4; ++b) control[m][4 * out + b] = static_cast<std::uint8_t>(4 * lane + b);
        ++out;
      }
      for (int b = 4 * out; b < 16; ++b) control[m][b] = 0x80;
    }
  }
};
inline constexpr CompressTable kCompress{};

// Per-double-lane shuffles of the same compression, as 32-bit indices for vpermps.
struct CompressTablePd {
  alignas(32) std::int32_t index[16][8];
  constexpr CompressTablePd() : index{} {
    for (int m = 0; m < 16; ++m) {
      int out = 0;
      for (int lane = 0; lane < 4; ++lane) {
        if (!(m & (1 << lane))) continue;
        index[m][2 * out] = 2 * lane;
        index[m][2 * out + 1] = 2 * lane + 1;
        ++out;
      }
    }
  }
};
inline constexpr CompressTablePd kCompressPd{};

[[gnu::target("avx2"), gnu::always_inline]] inline void store_kept_pd(double* out, __m256d v, int m) {
  const __m256i idx = _mm256_load_si256(reinterpret_cast<const __m256i*>(kCompressPd.index[m]));
  _mm256_storeu_pd(out, _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), idx)));
}
[[gnu::target("avx2"), gnu::always_inline]] inline void store_kept_u32(std::uint32_t* out, __m128i v, int m) {
  const __m128i ctl = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompress.control[m]));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_shuffle_epi8(v, ctl));
}

}  // namespace rheovane::dem::detail

#endif
