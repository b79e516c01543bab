// The force loop of one step, instantiated once per combination of effects: the inner contact list,
// a flat scan for touching pairs, the contact law over gathered structure-of-arrays columns in SIMD
// lanes, and the scatter in the original pair order (every sum formed as in a one-pair-at-a-time
// loop); and the work-balanced split of the rows between threads. Each thread adds straight into the
// sums of its own rows' atoms and into a ghost buffer for the others. The walls are in wall_loop.cpp.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "contact_gather.hpp"
#include "contact_kernel.hpp"
#include "contact_lanes.hpp"
#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/system.hpp"

namespace rheovane::dem {
namespace {

using detail::ContactLaw;

// The contact law over entries [0, n) of a batch; one lane per pair (see contact_batch.hpp).
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
[[gnu::always_inline]] inline void evaluate_lanes(detail::ContactBatch& b, std::size_t n, double dt) {
  using C = detail::ContactBatch;
  const double* __restrict const dx = b.col(C::dx);
  const double* __restrict const dy = b.col(C::dy);
  const double* __restrict const dz = b.col(C::dz);
  const double* __restrict const rsq = b.col(C::rsq);
  const double* __restrict const radsum = b.col(C::radsum);
  const double* __restrict const vx = b.col(C::vx);
  const double* __restrict const vy = b.col(C::vy);
  const double* __restrict const vz = b.col(C::vz);
  const double* __restrict const wx = b.col(C::wx);
  const double* __restrict const wy = b.col(C::wy);
  const double* __restrict const wz = b.col(C::wz);
  const double* __restrict const meff = b.col(C::meff);
  double* __restrict const shx = b.col(C::shx);
  double* __restrict const shy = b.col(C::shy);
  double* __restrict const shz = b.col(C::shz);
  double* __restrict const fx = b.col(C::fx);
  double* __restrict const fy = b.col(C::fy);
  double* __restrict const fz = b.col(C::fz);
  double* __restrict const tx = b.col(C::tx);
  double* __restrict const ty = b.col(C::ty);
  double* __restrict const tz = b.col(C::tz);
  const double* __restrict const ox = b.col(C::ox);
  const double* __restrict const oy = b.col(C::oy);
  const double* __restrict const oz = b.col(C::oz);
  const double* __restrict const arm = b.col(C::roll_arm);
  const double* __restrict const visc = b.col(C::roll_visc);
  double* __restrict const mx = b.col(C::mx);
  double* __restrict const my = b.col(C::my);
  double* __restrict const mz = b.col(C::mz);
  double* __restrict const diss = b.col(C::dissipated);
  double* __restrict const ov = b.col(C::overlap);
  const double* param[ContactLaw::kParams];
  for (std::size_t q = 0; q < ContactLaw::kParams; ++q) param[q] = b.col(C::params + q);
#pragma omp simd
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 sh{shx[k], shy[k], shz[k]};
    const ContactLaw law = ContactLaw::lane(param, k);
    detail::RollIn ro{};
    if constexpr (Rolling) ro = {{ox[k], oy[k], oz[k]}, arm[k], visc[k]};
    const detail::ContactOut c = law.template operator()<Friction, Rotation, Ledger, Rolling>(
        {dx[k], dy[k], dz[k]}, rsq[k], radsum[k], {vx[k], vy[k], vz[k]}, {wx[k], wy[k], wz[k]}, meff[k], dt, sh, ro);
    fx[k] = c.force.x;
    fy[k] = c.force.y;
    fz[k] = c.force.z;
    if constexpr (Rotation) {
      tx[k] = c.tor.x;
      ty[k] = c.tor.y;
      tz[k] = c.tor.z;
    }
    if constexpr (Rolling) {
      mx[k] = c.roll.x;
      my[k] = c.roll.y;
      mz[k] = c.roll.z;
    }
    if constexpr (Ledger) diss[k] = c.dissipated;
    if constexpr (Friction) {
      shx[k] = sh.x;
      shy[k] = sh.y;
      shz[k] = sh.z;
    }
    ov[k] = radsum[k] - std::sqrt(rsq[k]);
  }
}

// Compiled three times: for the x86-64 baseline (2 lanes), AVX2 (4) and AVX-512 (8), chosen once per
// run. No FMA in any, so all give the same bits (tests/dem/reproducibility_test.cpp checks this).
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void evaluate_batch(detail::ContactBatch& b, std::size_t n, double dt) {
  evaluate_lanes<Friction, Rotation, Ledger, Rolling>(b, n, dt);
}

#if defined(__x86_64__) && defined(__GNUC__)
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
[[gnu::target("avx2")]] void evaluate_batch_avx2(detail::ContactBatch& b, std::size_t n, double dt) {
  evaluate_lanes<Friction, Rotation, Ledger, Rolling>(b, n, dt);
}
// Eight lanes. AVX-512F implies FMA, which GCC would contract into (changing bits): contraction is off.
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
[[gnu::target("avx512f,prefer-vector-width=512"), gnu::optimize("fp-contract=off")]] void evaluate_batch_avx512(
    detail::ContactBatch& b, std::size_t n, double dt) {
  evaluate_lanes<Friction, Rotation, Ledger, Rolling>(b, n, dt);
}
#endif

constexpr std::size_t kChunk = detail::kContactChunk;
static_assert(kChunk < detail::ContactBatch::kCapacity, "a chunk must leave room for the row that ends it");

// a where the mask is all ones, b where it is zero: bit for bit, and without a branch.
[[gnu::always_inline]] inline double pick(std::uint64_t mask, double a, double b) {
  return std::bit_cast<double>((std::bit_cast<std::uint64_t>(a) & mask) | (std::bit_cast<std::uint64_t>(b) & ~mask));
}
[[gnu::always_inline]] inline Vec3 pick(std::uint64_t mask, Vec3 a, Vec3 b) {
  return {pick(mask, a.x, b.x), pick(mask, a.y, b.y), pick(mask, a.z, b.z)};
}

// The ledger's share of each entry [0, n): a broken contact's lost spring energy, else what the law
// dissipated, into the boundary column or the bulk one (+0 into the other) by the entry's flags, so the
// ordered scatter only adds. Selects on the bits: exactly de or +0.
void split_dissipation(detail::ContactBatch& b, std::size_t n) {
  using C = detail::ContactBatch;
  for (std::size_t e = 0; e < n; ++e) {
    const std::uint64_t broken = -static_cast<std::uint64_t>((b.flags[e] & C::kBroken) != 0);
    const double de = pick(broken, b.broken_energy[e], b.col(C::dissipated)[e]);
    const std::uint64_t boundary = -static_cast<std::uint64_t>((b.flags[e] & C::kBoundary) != 0);
    b.col(C::diss_boundary)[e] = pick(boundary, de, 0.0);
    b.col(C::diss_bulk)[e] = pick(boundary, 0.0, de);
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
// Eight entries at a time (the last group masked): the same selects.
[[gnu::target("avx512f,avx512vl,avx512bw")]] void split_dissipation_avx512(detail::ContactBatch& b, std::size_t n) {
  using C = detail::ContactBatch;
  const double* const diss = b.col(C::dissipated);
  const double* const lost = b.broken_energy.data();
  double* const to_boundary = b.col(C::diss_boundary);
  double* const to_bulk = b.col(C::diss_bulk);
  const std::uint8_t* const flags = b.flags.data();
  for (std::size_t e = 0; e < n; e += 8) {
    const std::size_t left = n - e;
    const auto lanes = static_cast<__mmask8>(left >= 8 ? 0xFFu : (1u << left) - 1u);
    const __m512i f = _mm512_cvtepu8_epi64(_mm_maskz_loadu_epi8(lanes, flags + e));
    const __mmask8 broken = _mm512_test_epi64_mask(f, _mm512_set1_epi64(C::kBroken));
    const __mmask8 boundary = _mm512_test_epi64_mask(f, _mm512_set1_epi64(C::kBoundary));
    const __m512d de = _mm512_mask_blend_pd(broken, _mm512_maskz_loadu_pd(lanes, diss + e), _mm512_maskz_loadu_pd(lanes, lost + e));
    _mm512_mask_storeu_pd(to_boundary + e, lanes, _mm512_maskz_mov_pd(boundary, de));
    _mm512_mask_storeu_pd(to_bulk + e, lanes, _mm512_maskz_mov_pd(static_cast<__mmask8>(~boundary), de));
  }
}
#endif

void split_dissipation(SimdLevel level, detail::ContactBatch& b, std::size_t n) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (level == SimdLevel::avx512) return split_dissipation_avx512(b, n);
#endif
  (void)level;
  split_dissipation(b, n);
}

}  // namespace

template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void detail::evaluate_contacts(SimdLevel level, ContactBatch& b, std::size_t n, double dt) {
#if defined(__x86_64__) && defined(__GNUC__)
  switch (level) {
    case SimdLevel::avx512: evaluate_batch_avx512<Friction, Rotation, Ledger, Rolling>(b, n, dt); break;
    case SimdLevel::avx2: evaluate_batch_avx2<Friction, Rotation, Ledger, Rolling>(b, n, dt); break;
    case SimdLevel::baseline: evaluate_batch<Friction, Rotation, Ledger, Rolling>(b, n, dt); break;
  }
#else
  (void)level;
  evaluate_batch<Friction, Rotation, Ledger, Rolling>(b, n, dt);
#endif
}

// A thread adds straight into the shared sums for the atoms of its own rows and into its ghost buffer
// for partners in other threads' rows (collected, and zeroed, by their owners).
struct System::ForceSums {
  Vec3* f;   // force sums of the thread's own rows' atoms (and of every atom on one thread)
  Vec3* tq;  // torque sums, likewise
  Vec3* gf;  // ghost force sums (partners in other threads' rows)
  Vec3* gt;
  std::size_t begin = 0, own = 0;  // the thread's rows [begin, begin + own)
  int thread = 0;
  detail::ContactBatch* batch = nullptr;
  std::size_t n = 0;  // entries gathered into the batch
  double max_ov = 0.0, diss_b = 0.0, diss_g = 0.0;
};

template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void System::compute_forces(int thread, int nthreads) {
  ForceSums fs{a_.force.data(), a_.torque.data(), nullptr, nullptr};
  fs.gf = nthreads > 1 ? fe_.thread_force[thread].data() : fs.f;
  fs.gt = nthreads > 1 ? fe_.thread_torque[thread].data() : fs.tq;
  fs.begin = fe_.row_split[static_cast<std::size_t>(thread)];
  fs.own = fe_.row_split[static_cast<std::size_t>(thread) + 1] - fs.begin;
  fs.thread = thread;
  fs.batch = &fe_.batch[thread];
  if (fe_.inner_stale) build_inner(thread, fs.begin, fs.begin + fs.own);
  const std::size_t kept = scan_inner(thread, Friction);
  fs.batch->ensure(fe_.law_param_count);
  gather_rows<Friction, Rotation, Ledger, Rolling>(fs, kept);
  ThreadAcc& acc = acc_[thread];
  acc.max_overlap = fs.max_ov;
  acc.diss_boundary += fs.diss_b;
  acc.diss_bulk += fs.diss_g;
}

// Gathers the kept slots row by row into the batch columns (geometry, kinematics, history, the law's
// packed parameters), and evaluates and scatters a chunk at a time: from the first row boundary at or
// past kChunk entries on. Only a row longer than a whole batch (ContactBatch::kCapacity) is split,
// and its own sum added in parts.
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void System::gather_rows(ForceSums& fs, std::size_t kept) {
  InnerList& in = fe_.inner[fs.thread];
  const std::uint32_t* const sel = fe_.sel[fs.thread].data();
  const detail::PairGather g{a_.pos.data(),       a_.vel.data(),        a_.omega.data(),     a_.radius.data(),
                             a_.meff_mass.data(), a_.inv_inertia.data(), a_.cls.data(),       in.s.data(),
                             in.j.data(),         in.i.data(),          in.sx.data(),        in.sy.data(),
                             in.rs.data(),        nl_.shear.data(),     nl_.held.data(),     in.held.data(),
                             cfg_.contacts.pair.data(), fe_.law_params.data(), detail::kRollCoreFraction / cfg_.dt};
  const std::uint32_t* const row_atom = in.i.data();
#if defined(__x86_64__) && defined(__GNUC__)
  const bool lanes = fe_.simd == SimdLevel::avx512 && !Rolling;
#else
  constexpr bool lanes = false;
#endif
  for (std::size_t q = 0; q < kept;) {
    std::size_t end = q + kChunk;
    if (end >= kept) {
      end = kept;
    } else {
      const std::uint32_t row = row_atom[sel[end - 1]];
      while (end < kept && end - q < detail::ContactBatch::kCapacity && row_atom[sel[end]] == row) ++end;
    }
    const std::size_t m = end - q;
    std::size_t e = 0;
#if defined(__x86_64__) && defined(__GNUC__)
    if (lanes) e = detail::gather_lanes<Friction, Rotation, Ledger>(g, sel + q, m, *fs.batch);
#endif
    for (; e < m; ++e) g.pair<Friction, Rotation, Ledger, Rolling>(sel[q + e], *fs.batch, e);
    fs.n = m;
    flush_batch<Friction, Rotation, Ledger, Rolling>(fs);
    q = end;
  }
}

// Evaluates the gathered entries, then scatters in entry (row) order, exactly as the one-pair-at-a-time
// loop summed: a row's own force is summed over its pairs first and added once; partners receive
// theirs pair by pair.
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void System::flush_batch(ForceSums& fs) {
  using C = detail::ContactBatch;
  detail::ContactBatch& b = *fs.batch;
  const std::size_t n = fs.n;
  if (n == 0) return;
  detail::evaluate_contacts<Friction, Rotation, Ledger, Rolling>(fe_.simd, b, n, cfg_.dt);
  if constexpr (Ledger) split_dissipation(fe_.simd, b, n);
  const double *bfx = b.col(C::fx), *bfy = b.col(C::fy), *bfz = b.col(C::fz);
  const double *btx = b.col(C::tx), *bty = b.col(C::ty), *btz = b.col(C::tz);
  const double *bmx = b.col(C::mx), *bmy = b.col(C::my), *bmz = b.col(C::mz);
  const double *bsx = b.col(C::shx), *bsy = b.col(C::shy), *bsz = b.col(C::shz);
  const double *bdb = b.col(C::diss_boundary), *bdg = b.col(C::diss_bulk);
  const double *bov = b.col(C::overlap), *brs = b.col(C::radsum);
  const double* const rad = a_.radius.data();
  Vec3* const shear = nl_.shear.data();
  Vec3 *const f = fs.f, *const tq = fs.tq, *const gf = fs.gf, *const gt = fs.gt;
  const std::uint8_t* const flags = b.flags.data();
  const std::uint32_t* const row_of = b.row_of.data();
  b.row_of[n] = std::numeric_limits<std::uint32_t>::max();  // the last entry ends its row
  // The running sums and the row range in locals: as members of fs (whose address the force loop
  // passes around) they would be reloaded and stored after every force store, a chain through memory.
  double max_ov = fs.max_ov, diss_b = fs.diss_b, diss_g = fs.diss_g;
  const std::size_t begin = fs.begin, own = fs.own;
  Vec3 fi{}, ti{};
  for (std::size_t e = 0; e < n; ++e) {
    const std::uint32_t i = row_of[e];
    const bool broken = (flags[e] & C::kBroken) != 0;
    if constexpr (Ledger) {
      // Both sums every entry, not a branch on the pair's kind: they start at +0 and never hold -0,
      // so adding +0 changes no bit.
      diss_b += bdb[e];
      diss_g += bdg[e];
    }
    if (!broken) {
      const std::uint32_t j = b.j[e];
      const double radi = rad[i];
      if constexpr (Friction) shear[b.slot[e]] = {bsx[e], bsy[e], bsz[e]};
      max_ov = std::max(max_ov, bov[e]);
      const Vec3 fc{bfx[e], bfy[e], bfz[e]};
      const bool mine = j - begin < own;
      fi += fc;
      (mine ? f : gf)[j] -= fc;
      if constexpr (Rotation) {
        const double radj = brs[e] - radi;
        ti.x -= radi * btx[e]; ti.y -= radi * bty[e]; ti.z -= radi * btz[e];
        Vec3& tj = (mine ? tq : gt)[j];
        tj.x -= radj * btx[e]; tj.y -= radj * bty[e]; tj.z -= radj * btz[e];
        if constexpr (Rolling) {
          ti.x += bmx[e]; ti.y += bmy[e]; ti.z += bmz[e];
          tj.x -= bmx[e]; tj.y -= bmy[e]; tj.z -= bmz[e];
        }
      }
    }
    // The row atom's own sums are added once, after its last pair, as a loop over rows would: a
    // select on the bits and an unconditional store, since most rows end after one or two pairs (GCC
    // turns a ?: on doubles into a branch here, which mispredicts about every other pair).
    const std::uint64_t last = -static_cast<std::uint64_t>(row_of[e + 1] != i);
    const Vec3 cur = f[i];
    f[i] = pick(last, cur + fi, cur);
    fi = pick(last, Vec3{}, fi);
    if constexpr (Rotation) {
      const Vec3 tcur = tq[i];
      tq[i] = pick(last, tcur + ti, tcur);
      ti = pick(last, Vec3{}, ti);
    }
  }
  fs.max_ov = max_ov;
  fs.diss_b = diss_b;
  fs.diss_g = diss_g;
  fs.n = 0;
}

// Per row, the cost of the force loop is about one unit per inner candidate (the scan) plus three per
// touching pair (the contact law); the weights come from the list just built, so the split follows the
// bed as it settles or dilates. Deterministic: the same state gives the same split.
void System::balance_rows(int nthreads) {
  const std::size_t n = a_.pos.size();
  const auto T = static_cast<std::size_t>(nthreads);
  fe_.row_split.assign(T + 1, n);
  fe_.row_split[0] = 0;
  if (T == 1) return;
  const double reach_extra = cfg_.inner_skin_fraction * cfg_.skin;  // the inner list's reach
  std::vector<double>& w = fe_.row_weight;
  w.resize(n + 1);
  w[0] = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double cost = 2.0;
    for (std::uint32_t s = nl_.row_start[i]; s < nl_.row_start[i + 1]; ++s) {
      const std::uint32_t j = nl_.partner[s];
      const double dx = a_.pos[i].x - a_.pos[j].x + nl_.shift_x(s), dy = a_.pos[i].y - a_.pos[j].y + nl_.shift_y(s),
                   dz = a_.pos[i].z - a_.pos[j].z;
      const double rsq = dx * dx + dy * dy + dz * dz, rs = a_.radius[i] + a_.radius[j], rr = rs + reach_extra;
      cost += 0.25 + (rsq < rr * rr ? 1.0 : 0.0) + (rsq < rs * rs ? 3.0 : 0.0);
    }
    w[i + 1] = w[i] + cost;
  }
  std::size_t i = 0;
  for (std::size_t t = 1; t < T; ++t) {
    const double target = w[n] * static_cast<double>(t) / static_cast<double>(T);
    while (i < n && w[i + 1] <= target) ++i;
    fe_.row_split[t] = std::max(i, fe_.row_split[t - 1]);
  }
}

template void System::compute_forces<false, false, false, false>(int, int);
template void System::compute_forces<false, false, true, false>(int, int);
template void System::compute_forces<false, true, false, false>(int, int);
template void System::compute_forces<false, true, true, false>(int, int);
template void System::compute_forces<true, false, false, false>(int, int);
template void System::compute_forces<true, false, true, false>(int, int);
template void System::compute_forces<true, true, false, false>(int, int);
template void System::compute_forces<true, true, true, false>(int, int);
// A rolling resistance acts on spins through friction's contacts: only with both.
template void System::compute_forces<true, true, false, true>(int, int);
template void System::compute_forces<true, true, true, true>(int, int);
template void detail::evaluate_contacts<false, false, false, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<false, false, true, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<false, true, false, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<false, true, true, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<true, false, false, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<true, false, true, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<true, true, false, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<true, true, true, false>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<true, true, false, true>(SimdLevel, detail::ContactBatch&, std::size_t, double);
template void detail::evaluate_contacts<true, true, true, true>(SimdLevel, detail::ContactBatch&, std::size_t, double);

}  // namespace rheovane::dem
