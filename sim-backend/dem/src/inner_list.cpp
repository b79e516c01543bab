// The inner contact list (System::InnerList): per thread, the neighbour-list slots that can touch
// before an atom has moved half the inner skin, as structure-of-arrays columns; and the flat scan that
// picks, each step, the slots that touch (or still hold history) for the force loop's gather, in lanes
// where the CPU has AVX-512 (the same arithmetic as the scalar scan, so the same slots).
#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>

#include "rheovane/dem/system.hpp"
#include "vec3_lanes.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace rheovane::dem {

void System::InnerList::reserve_slots(std::size_t n) {
  if (s.size() >= n) return;
  for (auto* v : {&s, &j, &i}) v->resize(n);
  for (auto* v : {&sx, &sy, &rs}) v->resize(n);
  held.resize(n);
}

std::size_t System::InnerList::bytes() const {
  return (row.capacity() + s.capacity() + j.capacity() + i.capacity()) * 4 +
         (sx.capacity() + sy.capacity() + rs.capacity()) * sizeof(double) + held.capacity();
}

namespace {

// The inner list's build reads the neighbour list's rows and writes the inner columns.
struct InnerBuild {
  const Vec3* x;
  const double* rad;
  const std::uint32_t* row_start;  // the neighbour list's rows
  const std::uint32_t* jl;
  const std::int16_t *ixl, *iyl;
  const std::uint8_t* held;
  double lx, ly, sk;
  std::uint32_t *os, *oj, *oi;
  double *osx, *osy, *ors;
  std::uint8_t* oh;

  // Rows [begin, end); row_end[r] is the kept count after row begin + r.
  void rows(std::size_t begin, std::size_t end, std::uint32_t* row_end) const {
    std::uint32_t n = 0;
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 xi = x[i];
      const double radi = rad[i];
      for (std::uint32_t s = row_start[i]; s < row_start[i + 1]; ++s) {
        const std::uint32_t j = jl[s];
        const double sx = ixl[s] * lx, sy = iyl[s] * ly;
        const double dx = xi.x - x[j].x + sx, dy = xi.y - x[j].y + sy, dz = xi.z - x[j].z;
        const double reach = radi + rad[j] + sk;
        const bool keep = (dx * dx + dy * dy + dz * dz < reach * reach) | (held[s] != 0);
        // Written whether kept or not, and overwritten by the next candidate if not: no branch.
        os[n] = s;
        oj[n] = j;
        oi[n] = static_cast<std::uint32_t>(i);
        osx[n] = sx;
        osy[n] = sy;
        ors[n] = radi + rad[j];
        oh[n] = held[s];
        n += keep ? 1u : 0u;
      }
      row_end[i - begin] = n;
    }
  }
};

#if defined(__x86_64__) && defined(__GNUC__)
#define RHEOVANE_AVX512 gnu::target("avx512f,avx512vl,avx512bw"), gnu::optimize("fp-contract=off")

// InnerBuild::rows four candidates at a time (the last group of a row masked): the same operations
// lane by lane and no FMA, so the same inner list; the kept candidates compressed in slot order.
struct InnerBuild4 {
  InnerBuild b;  // a copy: the compressed stores would otherwise reload every pointer after each

  // Rows [begin, end); row_end[r] is the kept count after row begin + r.
  [[RHEOVANE_AVX512]] void rows(std::size_t begin, std::size_t end, std::uint32_t* row_end) const {
    const Vec3* const x = b.x;
    const double* const rad = b.rad;
    const std::uint32_t* const jl = b.jl;
    const std::int16_t *const ixl = b.ixl, *const iyl = b.iyl;
    const std::uint8_t* const held = b.held;
    std::uint32_t *const os = b.os, *const oj = b.oj, *const oi = b.oi;
    double *const osx = b.osx, *const osy = b.osy, *const ors = b.ors;
    std::uint8_t* const oh = b.oh;
    const std::uint32_t* const row_start = b.row_start;
    const __m256d lx = _mm256_set1_pd(b.lx), ly = _mm256_set1_pd(b.ly), sk = _mm256_set1_pd(b.sk);
    std::uint32_t n = 0;
    for (std::size_t i = begin; i < end; ++i) {
      const __m256d xi = _mm256_set1_pd(x[i].x), yi = _mm256_set1_pd(x[i].y), zi = _mm256_set1_pd(x[i].z);
      const __m256d radi = _mm256_set1_pd(rad[i]);
      const __m128i row_atom = _mm_set1_epi32(static_cast<int>(i));
      const std::uint32_t last = row_start[i + 1];
      for (std::uint32_t s = row_start[i]; s < last; s += 4) {
        const std::uint32_t left = last - s;
        const auto lanes = static_cast<__mmask8>(left >= 4 ? 0xFu : (1u << left) - 1u);
        const __m128i j = _mm_maskz_loadu_epi32(lanes, jl + s);  // a lane left out reads atom 0
        alignas(16) std::uint32_t ja[4];
        _mm_store_si128(reinterpret_cast<__m128i*>(ja), j);
        __m256d xj, yj, zj;
        detail::load_xyz4(x, ja, xj, yj, zj);
        const __m256d sx = _mm256_mul_pd(_mm256_cvtepi32_pd(_mm_cvtepi16_epi32(_mm_maskz_loadu_epi16(lanes, ixl + s))), lx);
        const __m256d sy = _mm256_mul_pd(_mm256_cvtepi32_pd(_mm_cvtepi16_epi32(_mm_maskz_loadu_epi16(lanes, iyl + s))), ly);
        const __m256d dx = _mm256_add_pd(_mm256_sub_pd(xi, xj), sx);
        const __m256d dy = _mm256_add_pd(_mm256_sub_pd(yi, yj), sy);
        const __m256d dz = _mm256_sub_pd(zi, zj);
        const __m256d rs = _mm256_add_pd(radi, _mm256_setr_pd(rad[ja[0]], rad[ja[1]], rad[ja[2]], rad[ja[3]]));
        const __m256d reach = _mm256_add_pd(rs, sk);
        const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
        const __m128i h = _mm_cvtepu8_epi32(_mm_maskz_loadu_epi8(lanes, held + s));
        const auto keep = static_cast<__mmask8>(
            lanes & (_mm256_cmp_pd_mask(d2, _mm256_mul_pd(reach, reach), _CMP_LT_OQ) | _mm_test_epi32_mask(h, h)));
        const __m128i slot = _mm_add_epi32(_mm_set1_epi32(static_cast<int>(s)), _mm_setr_epi32(0, 1, 2, 3));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(os + n), _mm_maskz_compress_epi32(keep, slot));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(oj + n), _mm_maskz_compress_epi32(keep, j));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(oi + n), row_atom);
        _mm256_storeu_pd(osx + n, _mm256_maskz_compress_pd(keep, sx));
        _mm256_storeu_pd(osy + n, _mm256_maskz_compress_pd(keep, sy));
        _mm256_storeu_pd(ors + n, _mm256_maskz_compress_pd(keep, rs));
        const int held4 = _mm_cvtsi128_si32(_mm_cvtepi32_epi8(_mm_maskz_compress_epi32(keep, h)));
        std::memcpy(oh + n, &held4, 4);
        n += static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(keep)));
      }
      row_end[i - begin] = n;
    }
  }
};

#undef RHEOVANE_AVX512
#endif

}  // namespace

// Rows [begin, end): keeps the slots within radsum + inner skin now, or holding history (a contact
// that broke since the last step still has to be zeroed). Each atom's position is recorded so the step
// can tell when one has moved half the inner skin.
void System::build_inner(int thread, std::size_t begin, std::size_t end) {
  InnerList& in = fe_.inner[thread];
  const std::uint32_t* const rows = nl_.row_start.data();
  in.row.resize(end - begin + 1);
  // Four more: a compressed store writes four entries.
  in.reserve_slots((begin < end ? rows[end] - rows[begin] : 0) + 4);
  const InnerBuild b{a_.pos.data(),       a_.radius.data(),   rows,           nl_.partner.data(),
                     nl_.image_x.data(),  nl_.image_y.data(), nl_.held.data(), nl_.period_x,
                     nl_.period_y,        fe_.inner_skin,     in.s.data(),    in.j.data(),
                     in.i.data(),         in.sx.data(),       in.sy.data(),   in.rs.data(),
                     in.held.data()};
  in.row[0] = 0;
#if defined(__x86_64__) && defined(__GNUC__)
  if (fe_.simd == SimdLevel::avx512) {
    InnerBuild4{b}.rows(begin, end, in.row.data() + 1);
  } else
#endif
  {
    b.rows(begin, end, in.row.data() + 1);
  }
  std::copy(a_.pos.begin() + static_cast<std::ptrdiff_t>(begin), a_.pos.begin() + static_cast<std::ptrdiff_t>(end),
            a_.pos_at_inner.begin() + static_cast<std::ptrdiff_t>(begin));
}

std::size_t System::longest_inner_row() const {
  std::size_t longest = 0;
  for (const InnerList& in : fe_.inner) {
    for (std::size_t r = 0; r + 1 < in.row.size(); ++r) longest = std::max<std::size_t>(longest, in.row[r + 1] - in.row[r]);
  }
  return longest;
}

namespace {

// The scan's columns and its output.
struct ScanInput {
  const Vec3* x;
  const std::uint32_t *si, *sj;
  const double *sx, *sy, *rs;
  const std::uint8_t* held;
  std::uint32_t* sel;
};

// Slots [k, slots), one at a time; appends the kept ones to sel from `kept` on.
template <bool Friction>
std::size_t scan_scalar(const ScanInput& in, std::size_t k, std::size_t slots, std::size_t kept) {
  const Vec3* const x = in.x;
  for (; k < slots; ++k) {
    const Vec3 xi = x[in.si[k]], xj = x[in.sj[k]];
    const double ddx = xi.x - xj.x + in.sx[k], ddy = xi.y - xj.y + in.sy[k], ddz = xi.z - xj.z;
    bool keep = ddx * ddx + ddy * ddy + ddz * ddz < in.rs[k] * in.rs[k];
    if constexpr (Friction) keep = keep | (in.held[k] != 0);
    in.sel[kept] = static_cast<std::uint32_t>(k);
    kept += keep ? 1u : 0u;
  }
  return kept;
}

#if defined(__x86_64__) && defined(__GNUC__)
#define RHEOVANE_AVX512 gnu::target("avx512f,avx512vl"), gnu::optimize("fp-contract=off")

// The scan four slots at a time: positions load as one vector per atom and are transposed into x, y
// and z lanes (cheaper on Zen 4 than the gather instructions); the kept slots' numbers are compressed
// into sel in slot order. The scalar scan's operations lane by lane, no FMA: the same slots.
struct Scan4 {
  ScanInput in;  // a copy: the stores into sel would otherwise reload every pointer after each

  template <bool Friction>
  [[RHEOVANE_AVX512]] std::size_t run(std::size_t slots) const {
    std::size_t kept = 0, k = 0;
    const Vec3* const x = in.x;
    const std::uint32_t *const si = in.si, *const sj = in.sj;
    const double *const sx = in.sx, *const sy = in.sy, *const rs = in.rs;
    const std::uint8_t* const held = in.held;
    std::uint32_t* const sel = in.sel;
    __m128i idx = _mm_setr_epi32(0, 1, 2, 3);
    for (; k + 4 <= slots; k += 4) {
      __m256d xi, yi, zi, xj, yj, zj;
      detail::load_xyz4(x, si + k, xi, yi, zi);
      detail::load_xyz4(x, sj + k, xj, yj, zj);
      const __m256d dx = _mm256_add_pd(_mm256_sub_pd(xi, xj), _mm256_loadu_pd(sx + k));
      const __m256d dy = _mm256_add_pd(_mm256_sub_pd(yi, yj), _mm256_loadu_pd(sy + k));
      const __m256d dz = _mm256_sub_pd(zi, zj);
      const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
      const __m256d r = _mm256_loadu_pd(rs + k);
      __mmask8 keep = _mm256_cmp_pd_mask(d2, _mm256_mul_pd(r, r), _CMP_LT_OQ);
      if constexpr (Friction) {
        std::int32_t h4 = 0;
        std::memcpy(&h4, held + k, 4);
        keep |= _mm_cmpneq_epi32_mask(_mm_cvtepu8_epi32(_mm_cvtsi32_si128(h4)), _mm_setzero_si128());
      }
      _mm_storeu_si128(reinterpret_cast<__m128i*>(sel + kept), _mm_maskz_compress_epi32(keep, idx));
      kept += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(keep)));
      idx = _mm_add_epi32(idx, _mm_set1_epi32(4));
    }
    return scan_scalar<Friction>(in, k, slots, kept);
  }
};

#undef RHEOVANE_AVX512
#endif

}  // namespace

// A flat, branch-free scan over the thread's inner slots picks those that touch (or still hold
// history) into fe_.sel: no per-row loop whose trip count the branch predictor would have to guess.
std::size_t System::scan_inner(int thread, bool friction) {
  const InnerList& in = fe_.inner[thread];
  const std::size_t slots = in.row.back();
  std::vector<std::uint32_t>& sel = fe_.sel[thread];
  if (sel.size() < slots + 4) sel.resize(slots + 4);  // a compressed store writes four entries
  const ScanInput si{a_.pos.data(), in.i.data(),  in.j.data(),    in.sx.data(),
                     in.sy.data(),  in.rs.data(), in.held.data(), sel.data()};
#if defined(__x86_64__) && defined(__GNUC__)
  if (fe_.simd == SimdLevel::avx512) {
    const Scan4 scan{si};
    return friction ? scan.run<true>(slots) : scan.run<false>(slots);
  }
#endif
  return friction ? scan_scalar<true>(si, 0, slots, 0) : scan_scalar<false>(si, 0, slots, 0);
}

}  // namespace rheovane::dem
