#pragma once
// The force loop's gather: each kept inner slot's pair geometry, kinematics, shear history and the
// contact law's packed parameters into one entry of the contact batch (contact_batch.hpp). PairGather
// does one pair at a time on any CPU; gather_lanes four at a time where the CPU has AVX-512, with the
// same operations lane by lane (no FMA), so both fill the batch with the same bits. Used by
// force_loop.cpp only. Internal header.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/contact_law.hpp"
#include "rheovane/dem/vec3.hpp"
#include "contact_kernel.hpp"
#include "vec3_lanes.hpp"

namespace rheovane::dem::detail {

// What the gather reads and writes: the atoms' columns, the inner list's (System::InnerList), the
// history, and the contact tables.
struct PairGather {
  const Vec3 *x, *v, *w;
  const double *rad, *mm, *inv_inertia;
  const std::uint8_t* cls;
  const std::uint32_t *slot_s, *slot_j, *slot_i;  // inner slot k: neighbour-list slot, partner, row atom
  const double *slot_sx, *slot_sy, *slot_rs;      // its periodic shift and radius sum
  Vec3* shear;
  std::uint8_t* held;          // per neighbour-list slot
  std::uint8_t* inner_held;    // per inner slot
  const ContactParams* table;  // per ordered pair of atom classes
  const double* law;           // ContactLaw::kParams packed values per pair of classes
  double core_per_inertia;     // the rolling resistance's viscous core per unit I* (kRollCoreFraction / dt)

  // Inner slot k into entry e. Each entry records its row atom and reloads that atom's data (the same
  // values for every pair of a row): most rows hold one or two kept pairs, so a branch on the row
  // changing would mispredict about every other pair.
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  [[gnu::always_inline]] void pair(std::size_t k, ContactBatch& b, std::size_t e) const {
    using C = ContactBatch;
    const std::uint32_t i = slot_i[k], j = slot_j[k], s = slot_s[k];
    const double sx = slot_sx[k], sy = slot_sy[k], rs = slot_rs[k];
    const Vec3 xi = x[i], vi = v[i];
    const double radi = rad[i], mi = mm[i];
    // The columns' base read once (b.col would reload it after each byte store below, which may
    // alias the batch's vectors).
    double* const base = b.data.data();
    auto col = [base](std::size_t c) { return base + c * C::kCapacity; };
    // The scan's arithmetic again, for the kept slots only: the same bits, without storing the
    // geometry of every candidate.
    const double gdx = xi.x - x[j].x + sx, gdy = xi.y - x[j].y + sy, gdz = xi.z - x[j].z;
    const double rsq = gdx * gdx + gdy * gdy + gdz * gdz;
    const auto pair_class = static_cast<std::size_t>(cls[i] * kAtomClasses + cls[j]);
    const ContactParams& p = table[pair_class];
    std::uint8_t fl = p.boundary ? C::kBoundary : 0;
    if (rsq >= rs * rs) {
      // Contact broken: LAMMPS zeroes the history; its stored spring energy is lost.
      fl |= C::kBroken;
      if constexpr (Ledger) b.broken_energy[e] = ContactLaw::of(p).history_energy(shear[s]);
      shear[s] = Vec3{};
      held[s] = 0;
      inner_held[k] = 0;
    } else if constexpr (Friction) {
      held[s] = 1;
      inner_held[k] = 1;
    }
    b.flags[e] = fl;
    b.j[e] = j;
    b.slot[e] = s;
    b.row_of[e] = i;
    col(C::dx)[e] = gdx;
    col(C::dy)[e] = gdy;
    col(C::dz)[e] = gdz;
    col(C::rsq)[e] = rsq;
    col(C::radsum)[e] = rs;
    const double mj = mm[j];
    // Equal masses (nearly every grain-grain contact) need no division.
    col(C::meff)[e] = mi == mj ? 0.5 * mi : mi * mj / (mi + mj);
    col(C::vx)[e] = vi.x - v[j].x;
    col(C::vy)[e] = vi.y - v[j].y;
    col(C::vz)[e] = vi.z - v[j].z;
    if constexpr (Rotation) {
      const Vec3 wi{radi * w[i].x, radi * w[i].y, radi * w[i].z};
      const double radj = rs - radi;
      col(C::wx)[e] = wi.x + radj * w[j].x;
      col(C::wy)[e] = wi.y + radj * w[j].y;
      col(C::wz)[e] = wi.z + radj * w[j].z;
    }
    if constexpr (Rolling) {
      const double radj = rs - radi;
      col(C::ox)[e] = w[i].x - w[j].x;
      col(C::oy)[e] = w[i].y - w[j].y;
      col(C::oz)[e] = w[i].z - w[j].z;
      col(C::roll_arm)[e] = p.mu_roll * (radi * radj / rs);
      col(C::roll_visc)[e] = core_per_inertia / (inv_inertia[i] + inv_inertia[j]);
    }
    const double* const packed = law + pair_class * ContactLaw::kParams;
    for (std::size_t q = 0; q < ContactLaw::kParams; ++q) col(C::params + q)[e] = packed[q];
    if constexpr (Friction) {
      col(C::shx)[e] = shear[s].x;
      col(C::shy)[e] = shear[s].y;
      col(C::shz)[e] = shear[s].z;
    }
  }
};

#if defined(__x86_64__) && defined(__GNUC__)
#define RHEOVANE_AVX512 gnu::target("avx512f,avx512vl"), gnu::optimize("fp-contract=off")

// Four lanes of the gather: per-atom vectors through vec3_lanes.hpp's transposes.
struct Lanes4 {
  using Index = std::uint32_t[4];

  [[RHEOVANE_AVX512]] static void load(const Vec3* p, const Index& a, __m256d& X, __m256d& Y, __m256d& Z) {
    load_xyz4(p, a, X, Y, Z);
  }
  [[RHEOVANE_AVX512]] static __m256d load(const double* p, const Index& a) {
    return _mm256_setr_pd(p[a[0]], p[a[1]], p[a[2]], p[a[3]]);
  }
  // Four inner slots and their atoms and neighbour-list slots.
  struct Group {
    Index k, i, j, s;
  };

  // Inner slots sel[0..3] into entries [e, e + 4): PairGather::pair's operations in lanes, as steps.
  template <bool Friction, bool Rotation, bool Ledger>
  [[RHEOVANE_AVX512]] static void pairs(const PairGather& g, const std::uint32_t* sel, ContactBatch& b,
                                        std::size_t e) {
    Group q;
    for (int l = 0; l < 4; ++l) {
      q.k[l] = sel[l];
      q.i[l] = g.slot_i[q.k[l]];
      q.j[l] = g.slot_j[q.k[l]];
      q.s[l] = g.slot_s[q.k[l]];
    }
    double* const base = b.data.data() + e;
    __m256d rs;
    const unsigned broken = geometry(g, q, base, rs);
    kinematics<Rotation>(g, q, rs, base);
    std::size_t pair_class[4];
    classes(g, q, broken, b, e, pair_class);
    history<Friction, Ledger>(g, q, broken, pair_class, b, e);
  }

  // The pair vector, its square, the radius sum; returns the lanes whose contact broke.
  [[RHEOVANE_AVX512, gnu::always_inline]] static inline unsigned geometry(const PairGather& g, const Group& q,
                                                                          double* base, __m256d& rs) {
    using C = ContactBatch;
    __m256d xi, yi, zi, xj, yj, zj;
    load(g.x, q.i, xi, yi, zi);
    load(g.x, q.j, xj, yj, zj);
    const __m256d dx = _mm256_add_pd(_mm256_sub_pd(xi, xj), load(g.slot_sx, q.k));
    const __m256d dy = _mm256_add_pd(_mm256_sub_pd(yi, yj), load(g.slot_sy, q.k));
    const __m256d dz = _mm256_sub_pd(zi, zj);
    const __m256d rsq = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
    rs = load(g.slot_rs, q.k);
    _mm256_storeu_pd(base + C::dx * C::kCapacity, dx);
    _mm256_storeu_pd(base + C::dy * C::kCapacity, dy);
    _mm256_storeu_pd(base + C::dz * C::kCapacity, dz);
    _mm256_storeu_pd(base + C::rsq * C::kCapacity, rsq);
    _mm256_storeu_pd(base + C::radsum * C::kCapacity, rs);
    return static_cast<unsigned>(_mm256_cmp_pd_mask(rsq, _mm256_mul_pd(rs, rs), _CMP_GE_OQ));
  }

  // The effective mass, the relative velocity and (with Rotation) the radius-weighted spins.
  template <bool Rotation>
  [[RHEOVANE_AVX512, gnu::always_inline]] static inline void kinematics(const PairGather& g, const Group& q,
                                                                        __m256d rs, double* base) {
    using C = ContactBatch;
    const __m256d mi = load(g.mm, q.i), mj = load(g.mm, q.j);
    // Both of the scalar code's branches, blended: the division's result is dropped where mi == mj.
    const __m256d meff = _mm256_mask_blend_pd(_mm256_cmp_pd_mask(mi, mj, _CMP_EQ_OQ),
                                              _mm256_div_pd(_mm256_mul_pd(mi, mj), _mm256_add_pd(mi, mj)),
                                              _mm256_mul_pd(_mm256_set1_pd(0.5), mi));
    _mm256_storeu_pd(base + C::meff * C::kCapacity, meff);
    __m256d vxi, vyi, vzi, vxj, vyj, vzj;
    load(g.v, q.i, vxi, vyi, vzi);
    load(g.v, q.j, vxj, vyj, vzj);
    _mm256_storeu_pd(base + C::vx * C::kCapacity, _mm256_sub_pd(vxi, vxj));
    _mm256_storeu_pd(base + C::vy * C::kCapacity, _mm256_sub_pd(vyi, vyj));
    _mm256_storeu_pd(base + C::vz * C::kCapacity, _mm256_sub_pd(vzi, vzj));
    if constexpr (Rotation) {
      const __m256d radi = load(g.rad, q.i), radj = _mm256_sub_pd(rs, radi);
      __m256d wxi, wyi, wzi, wxj, wyj, wzj;
      load(g.w, q.i, wxi, wyi, wzi);
      load(g.w, q.j, wxj, wyj, wzj);
      _mm256_storeu_pd(base + C::wx * C::kCapacity, _mm256_add_pd(_mm256_mul_pd(radi, wxi), _mm256_mul_pd(radj, wxj)));
      _mm256_storeu_pd(base + C::wy * C::kCapacity, _mm256_add_pd(_mm256_mul_pd(radi, wyi), _mm256_mul_pd(radj, wyj)));
      _mm256_storeu_pd(base + C::wz * C::kCapacity, _mm256_add_pd(_mm256_mul_pd(radi, wzi), _mm256_mul_pd(radj, wzj)));
    }
  }

  // Each pair's class: its flags and the law's packed parameters; the atoms and slots per entry.
  [[RHEOVANE_AVX512, gnu::always_inline]] static inline void classes(const PairGather& g, const Group& q,
                                                                     unsigned broken, ContactBatch& b, std::size_t e,
                                                                     std::size_t (&pair_class)[4]) {
    using C = ContactBatch;
    std::uint32_t flags = 0;
    for (int l = 0; l < 4; ++l) {
      pair_class[l] = static_cast<std::size_t>(g.cls[q.i[l]] * kAtomClasses + g.cls[q.j[l]]);
      const std::uint32_t fl = (g.table[pair_class[l]].boundary ? C::kBoundary : 0u) | ((broken >> l) & 1u) * C::kBroken;
      flags |= fl << (8 * l);
    }
    std::memcpy(b.flags.data() + e, &flags, 4);
    std::memcpy(b.j.data() + e, q.j, sizeof q.j);
    std::memcpy(b.slot.data() + e, q.s, sizeof q.s);
    std::memcpy(b.row_of.data() + e, q.i, sizeof q.i);
    double* const base = b.data.data() + e;
    if constexpr (ContactLaw::kParams == 4) {
      __m256d param[4];
      transpose4(g.law, pair_class, param);
      for (std::size_t p = 0; p < 4; ++p) _mm256_storeu_pd(base + (C::params + p) * C::kCapacity, param[p]);
    } else {
      for (int l = 0; l < 4; ++l) {
        const double* const packed = g.law + pair_class[l] * ContactLaw::kParams;
        for (std::size_t p = 0; p < ContactLaw::kParams; ++p) base[(C::params + p) * C::kCapacity + l] = packed[p];
      }
    }
  }

  // The shear history into the batch (zero for a broken contact, as after PairGather's reset), the
  // held flags, and the broken contacts' reset (rare): history zeroed, its spring energy booked.
  template <bool Friction, bool Ledger>
  [[RHEOVANE_AVX512, gnu::always_inline]] static inline void history(const PairGather& g, const Group& q,
                                                                     unsigned broken, const std::size_t (&pair_class)[4],
                                                                     ContactBatch& b, std::size_t e) {
    using C = ContactBatch;
    if constexpr (Friction) {
      double* const base = b.data.data() + e;
      __m256d hx, hy, hz;
      load(g.shear, q.s, hx, hy, hz);
      const auto kept = static_cast<__mmask8>(~broken & 0xFu);
      _mm256_storeu_pd(base + C::shx * C::kCapacity, _mm256_maskz_mov_pd(kept, hx));
      _mm256_storeu_pd(base + C::shy * C::kCapacity, _mm256_maskz_mov_pd(kept, hy));
      _mm256_storeu_pd(base + C::shz * C::kCapacity, _mm256_maskz_mov_pd(kept, hz));
      for (int l = 0; l < 4; ++l) {
        const auto h = static_cast<std::uint8_t>(((broken >> l) & 1u) ^ 1u);
        g.held[q.s[l]] = h;
        g.inner_held[q.k[l]] = h;
      }
    }
    for (unsigned m = broken; m != 0; m &= m - 1) {
      const int l = std::countr_zero(m);
      if constexpr (Ledger) b.broken_energy[e + l] = ContactLaw::of(g.table[pair_class[l]]).history_energy(g.shear[q.s[l]]);
      g.shear[q.s[l]] = Vec3{};
      g.held[q.s[l]] = 0;
      g.inner_held[q.k[l]] = 0;
    }
  }
};

// Inner slots sel[0, m) into entries [0, m), four at a time; returns how many it did (a multiple of
// four), the rest being PairGather's.
template <bool Friction, bool Rotation, bool Ledger>
[[RHEOVANE_AVX512]] inline std::size_t gather_lanes(const PairGather& g, const std::uint32_t* sel, std::size_t m,
                                                     ContactBatch& b) {
  std::size_t e = 0;
  for (; e + 4 <= m; e += 4) Lanes4::pairs<Friction, Rotation, Ledger>(g, sel + e, b, e);
  return e;
}

#undef RHEOVANE_AVX512
#endif

}  // namespace rheovane::dem::detail
