// The force loop of one step, instantiated once per combination of effects: the inner contact list,
// a flat scan for touching pairs, the contact law over gathered structure-of-arrays columns in SIMD
// lanes, and the scatter in the original pair order (every sum formed as in a one-pair-at-a-time
// loop); walls; and the work-balanced split of the rows between threads. Each thread adds straight
// into the sums of its own rows' atoms and into a ghost buffer for the others.
#include <algorithm>
#include <cmath>
#include <limits>

#include "contact_kernel.hpp"
#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/system.hpp"

namespace rheovane::dem {
namespace {

// The contact law over entries [0, n) of a batch; one lane per pair (see contact_batch.hpp).
template <bool Friction, bool Rotation, bool Ledger>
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
  const double* __restrict const kn = b.col(C::kn);
  const double* __restrict const kt = b.col(C::kt);
  const double* __restrict const gn = b.col(C::gamma_n);
  const double* __restrict const mu = b.col(C::mu);
  double* __restrict const shx = b.col(C::shx);
  double* __restrict const shy = b.col(C::shy);
  double* __restrict const shz = b.col(C::shz);
  double* __restrict const fx = b.col(C::fx);
  double* __restrict const fy = b.col(C::fy);
  double* __restrict const fz = b.col(C::fz);
  double* __restrict const tx = b.col(C::tx);
  double* __restrict const ty = b.col(C::ty);
  double* __restrict const tz = b.col(C::tz);
  double* __restrict const diss = b.col(C::dissipated);
  double* __restrict const ov = b.col(C::overlap);
#pragma omp simd
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 sh{shx[k], shy[k], shz[k]};
    const detail::ContactOut c = detail::contact_force<Friction, Rotation, Ledger>(
        {dx[k], dy[k], dz[k]}, rsq[k], radsum[k], {vx[k], vy[k], vz[k]}, {wx[k], wy[k], wz[k]}, meff[k],
        {kn[k], kt[k], gn[k], mu[k]}, dt, sh);
    fx[k] = c.force.x;
    fy[k] = c.force.y;
    fz[k] = c.force.z;
    if constexpr (Rotation) {
      tx[k] = c.tor.x;
      ty[k] = c.tor.y;
      tz[k] = c.tor.z;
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

// Compiled twice: for the x86-64 baseline (2 lanes) and for AVX2 (4 lanes), chosen once per run. No
// FMA in either, so both give the same bits (tests/dem/reproducibility_test.cpp checks this).
template <bool Friction, bool Rotation, bool Ledger>
void evaluate_batch(detail::ContactBatch& b, std::size_t n, double dt) {
  evaluate_lanes<Friction, Rotation, Ledger>(b, n, dt);
}

#if defined(__x86_64__) && defined(__GNUC__)
template <bool Friction, bool Rotation, bool Ledger>
[[gnu::target("avx2")]] void evaluate_batch_avx2(detail::ContactBatch& b, std::size_t n, double dt) {
  evaluate_lanes<Friction, Rotation, Ledger>(b, n, dt);
}
#endif

}  // namespace

template <bool Friction, bool Rotation, bool Ledger>
void System::compute_forces(int thread, int nthreads) {
  using C = detail::ContactBatch;
  // A thread adds straight into the shared sums for the atoms of its own rows and into its ghost
  // buffer for partners in other threads' rows (collected, and zeroed, by their owners).
  Vec3* const f = force_.data();
  Vec3* const tq = torque_.data();
  Vec3* const gf = nthreads > 1 ? thread_force_[thread].data() : f;
  Vec3* const gt = nthreads > 1 ? thread_torque_[thread].data() : tq;
  ThreadAcc& acc = acc_[thread];
  const double dt = cfg_.dt;
  const ContactTable& table = cfg_.contacts;
  const Vec3* const x = pos_.data();
  const Vec3* const v = vel_.data();
  const Vec3* const w = omega_.data();
  const double* const rad = radius_.data();
  const double* const mm = meff_mass_.data();
  const std::uint8_t* const cls = cls_.data();
  Vec3* const shear = nl_.shear.data();
  std::uint8_t* const held = nl_.held.data();
  double max_ov = 0.0, diss_b = 0.0, diss_g = 0.0;
  const std::size_t begin = row_split_[static_cast<std::size_t>(thread)];
  const std::size_t end = row_split_[static_cast<std::size_t>(thread) + 1];
  const std::size_t own = end - begin;
  if (inner_stale_) build_inner(thread, begin, end);
  const std::uint32_t* const irow = inner_[thread].row.data();
  const InnerSlot* const isl = inner_[thread].slot.data();
  detail::ContactBatch& b = batch_[thread];
  std::vector<std::uint32_t>& b_sel = sel_[thread];
  constexpr std::size_t kChunk = 64;  // entries per evaluation: the columns stay in L1
  const bool wide = simd_wide_;
  b.row_atom.clear();
  b.row_first.clear();
  std::size_t n = 0;

  // Scatter in row order, exactly as the one-pair-at-a-time loop summed: a row's own force is summed
  // over its pairs first and added once; partners receive theirs pair by pair.
  auto flush = [&] {
    if (n == 0) return;
#if defined(__x86_64__) && defined(__GNUC__)
    if (wide) evaluate_batch_avx2<Friction, Rotation, Ledger>(b, n, dt);
    else evaluate_batch<Friction, Rotation, Ledger>(b, n, dt);
#else
    evaluate_batch<Friction, Rotation, Ledger>(b, n, dt);
#endif
    const double *bfx = b.col(C::fx), *bfy = b.col(C::fy), *bfz = b.col(C::fz);
    const double *btx = b.col(C::tx), *bty = b.col(C::ty), *btz = b.col(C::tz);
    const double *bsx = b.col(C::shx), *bsy = b.col(C::shy), *bsz = b.col(C::shz);
    const double *bdiss = b.col(C::dissipated), *bov = b.col(C::overlap), *brs = b.col(C::radsum);
    const std::size_t rows = b.row_atom.size();
    for (std::size_t r = 0; r < rows; ++r) {
      const std::uint32_t i = b.row_atom[r];
      const std::size_t e0 = b.row_first[r], e1 = r + 1 < rows ? b.row_first[r + 1] : n;
      const double radi = rad[i];
      Vec3 fi{}, ti{};
      for (std::size_t e = e0; e < e1; ++e) {
        const bool broken = (b.flags[e] & C::kBroken) != 0;
        if constexpr (Ledger) {
          const double de = broken ? b.broken_energy[e] : bdiss[e];
          if (b.flags[e] & C::kBoundary) diss_b += de; else diss_g += de;
        }
        if (broken) continue;
        const std::uint32_t j = b.j[e];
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
        }
      }
      f[i] += fi;
      if constexpr (Rotation) tq[i] += ti;
    }
    n = 0;
    b.row_atom.clear();
    b.row_first.clear();
  };

  // 1. A flat, branch-free scan over the thread's inner slots picks those that touch (or still hold
  //    history): no per-row loop whose trip count the branch predictor would have to guess.
  const std::size_t slots = irow[end - begin];
  if (b_sel.size() < slots) b_sel.resize(slots);
  std::uint32_t* const sel = b_sel.data();
  std::size_t kept = 0;
  for (std::size_t k = 0; k < slots; ++k) {
    const InnerSlot& is = isl[k];
    const Vec3 xi = x[is.i], xj = x[is.j];
    const double ddx = xi.x - xj.x + is.sx, ddy = xi.y - xj.y + is.sy, ddz = xi.z - xj.z;
    bool keep = ddx * ddx + ddy * ddy + ddz * ddz < is.rs * is.rs;
    if constexpr (Friction) keep = keep | (held[is.s] != 0);
    sel[kept] = static_cast<std::uint32_t>(k);
    kept += keep ? 1u : 0u;
  }
  // 2. Gather the kept slots row by row into the batch columns; evaluate and scatter a chunk at a
  //    time, always at a row boundary.
  b.ensure(kChunk + inner_[thread].longest_row);
  std::uint32_t row = std::numeric_limits<std::uint32_t>::max();
  Vec3 xi{}, vi{}, wi{};
  double radi = 0.0, mi = 0.0;
  int ci = 0;
  double* const cap = b.data.data();
  const std::size_t stride = b.capacity;
  auto col = [cap, stride](C::Column c) { return cap + c * stride; };
  for (std::size_t q = 0; q < kept; ++q, ++n) {
    const InnerSlot& is = isl[sel[q]];
    if (is.i != row) {
      if (n >= kChunk) flush();
      row = is.i;
      b.row_atom.push_back(row);
      b.row_first.push_back(static_cast<std::uint32_t>(n));
      xi = x[row];
      vi = v[row];
      radi = rad[row];
      mi = mm[row];
      ci = cls[row];
      if constexpr (Rotation) wi = {radi * w[row].x, radi * w[row].y, radi * w[row].z};
    }
    // The scan's arithmetic again, for the kept slots only: the same bits, without storing the
    // geometry of every candidate.
    const std::uint32_t j = is.j, s = is.s;
    const double gdx = xi.x - x[j].x + is.sx, gdy = xi.y - x[j].y + is.sy, gdz = xi.z - x[j].z;
    const PairGeometry g{gdx, gdy, gdz, gdx * gdx + gdy * gdy + gdz * gdz, is.rs, j, s};
    const ContactParams& p = table.of(ci, cls[j]);
    std::uint8_t fl = p.boundary ? C::kBoundary : 0;
    if (g.rsq >= g.radsum * g.radsum) {
      // Contact broken: LAMMPS zeroes the history; its stored spring energy is lost.
      fl |= C::kBroken;
      if constexpr (Ledger) {
        const Vec3& h = shear[s];
        b.broken_energy[n] = 0.5 * p.kt * (h.x * h.x + h.y * h.y + h.z * h.z);
      }
      shear[s] = Vec3{};
      held[s] = 0;
    } else if constexpr (Friction) {
      held[s] = 1;
    }
    b.flags[n] = fl;
    b.j[n] = j;
    b.slot[n] = s;
    col(C::dx)[n] = g.dx;
    col(C::dy)[n] = g.dy;
    col(C::dz)[n] = g.dz;
    col(C::rsq)[n] = g.rsq;
    col(C::radsum)[n] = g.radsum;
    const double mj = mm[j];
    // Equal masses (nearly every grain-grain contact) need no division.
    col(C::meff)[n] = mi == mj ? 0.5 * mi : mi * mj / (mi + mj);
    col(C::vx)[n] = vi.x - v[j].x;
    col(C::vy)[n] = vi.y - v[j].y;
    col(C::vz)[n] = vi.z - v[j].z;
    if constexpr (Rotation) {
      const double radj = g.radsum - radi;
      col(C::wx)[n] = wi.x + radj * w[j].x;
      col(C::wy)[n] = wi.y + radj * w[j].y;
      col(C::wz)[n] = wi.z + radj * w[j].z;
    }
    col(C::kn)[n] = p.kn;
    col(C::kt)[n] = p.kt;
    col(C::gamma_n)[n] = p.gamma_n;
    col(C::mu)[n] = p.mu;
    if constexpr (Friction) {
      col(C::shx)[n] = shear[s].x;
      col(C::shy)[n] = shear[s].y;
      col(C::shz)[n] = shear[s].z;
    }
  }
  flush();
  acc.max_overlap = max_ov;
  acc.diss_boundary += diss_b;
  acc.diss_bulk += diss_g;
}

// Rows [begin, end): keeps the slots within radsum + inner skin now, or holding history (a contact
// that broke since the last step still has to be zeroed). Each atom's position is recorded so the step
// can tell when one has moved half the inner skin.
void System::build_inner(int thread, std::size_t begin, std::size_t end) {
  InnerList& in = inner_[thread];
  const Vec3* const x = pos_.data();
  const double* const rad = radius_.data();
  const std::uint32_t* const rows = nl_.row_start.data();
  const std::uint32_t* const jl = nl_.partner.data();
  const std::int16_t* const ixl = nl_.image_x.data();
  const std::int16_t* const iyl = nl_.image_y.data();
  const std::uint8_t* const held = nl_.held.data();
  const double lx = nl_.period_x, ly = nl_.period_y;
  const double sk = inner_skin_;
  in.row.resize(end - begin + 1);
  in.longest_row = 0;
  const std::size_t slots = begin < end ? rows[end] - rows[begin] : 0;
  if (in.slot.size() < slots) in.slot.resize(slots);
  InnerSlot* const out = in.slot.data();
  std::uint32_t n = 0;
  in.row[0] = 0;
  for (std::size_t i = begin; i < end; ++i) {
    const Vec3 xi = x[i];
    const double radi = rad[i];
    for (std::uint32_t s = rows[i]; s < rows[i + 1]; ++s) {
      const std::uint32_t j = jl[s];
      const double sx = ixl[s] * lx, sy = iyl[s] * ly;
      const double dx = xi.x - x[j].x + sx, dy = xi.y - x[j].y + sy, dz = xi.z - x[j].z;
      const double reach = radi + rad[j] + sk;
      const bool keep = (dx * dx + dy * dy + dz * dz < reach * reach) | (held[s] != 0);
      out[n] = {s, j, static_cast<std::uint32_t>(i), sx, sy, radi + rad[j]};
      n += keep ? 1u : 0u;
    }
    in.row[i - begin + 1] = n;
    in.longest_row = std::max<std::size_t>(in.longest_row, n - in.row[i - begin]);
    pos_at_inner_[i] = xi;
  }
}

// Per row, the cost of the force loop is about one unit per inner candidate (the scan) plus three per
// touching pair (the contact law); the weights come from the list just built, so the split follows the
// bed as it settles or dilates. Deterministic: the same state gives the same split.
void System::balance_rows(int nthreads) {
  const std::size_t n = pos_.size();
  const auto T = static_cast<std::size_t>(nthreads);
  row_split_.assign(T + 1, n);
  row_split_[0] = 0;
  if (T == 1) return;
  const double reach_extra = kInnerSkinFraction * cfg_.skin;
  std::vector<double>& w = row_weight_;
  w.resize(n + 1);
  w[0] = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double cost = 2.0;
    for (std::uint32_t s = nl_.row_start[i]; s < nl_.row_start[i + 1]; ++s) {
      const std::uint32_t j = nl_.partner[s];
      const double dx = pos_[i].x - pos_[j].x + nl_.shift_x(s), dy = pos_[i].y - pos_[j].y + nl_.shift_y(s),
                   dz = pos_[i].z - pos_[j].z;
      const double rsq = dx * dx + dy * dy + dz * dz, rs = radius_[i] + radius_[j], rr = rs + reach_extra;
      cost += 0.25 + (rsq < rr * rr ? 1.0 : 0.0) + (rsq < rs * rs ? 3.0 : 0.0);
    }
    w[i + 1] = w[i] + cost;
  }
  std::size_t i = 0;
  for (std::size_t t = 1; t < T; ++t) {
    const double target = w[n] * static_cast<double>(t) / static_cast<double>(T);
    while (i < n && w[i + 1] <= target) ++i;
    row_split_[t] = std::max(i, row_split_[t - 1]);
  }
}

template <bool Friction, bool Rotation, bool Ledger>
void System::wall_forces(int thread, std::size_t begin, std::size_t end) {
  ThreadAcc& acc = acc_[thread];
  for (Vec3& r : acc.wall_reaction) r = {};
  acc.drive_power = 0.0;
  if (walls_.empty()) return;
  const ContactParams& p = cfg_.contacts.wall;
  const double dt = cfg_.dt;
  // Walls act on free grains and on body members (a glued block on an incline), not on the driven plate.
  const std::size_t n = pos_.size();
  double max_ov = acc.max_overlap, diss = 0.0;
  for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
    const Wall& wall = walls_[wi];
    const double zw = wall_z(wi);
    Vec3 vw{};
    if (wall.driven) vw.z = drive_.v(t_);
    if (wall.body >= 0) vw = {0.0, 0.0, bodies_[wall.body].vel.z};
    Vec3 reaction{};
    Vec3* const hist = wall_shear_.data() + wi * n;
    for (std::size_t i = begin; i < end; ++i) {
      if (cls_[i] == static_cast<std::uint8_t>(AtomClass::bottom)) continue;
      Vec3 d;
      double h = 0.0;
      const double radi = radius_[i];
      if (!detail::wall_contact_vector(wall, zw, pos_[i], radi, d, h)) {
        if constexpr (Friction) {
          if constexpr (Ledger) diss += 0.5 * p.kt * norm2(hist[i]);
          hist[i] = Vec3{};
        }
        continue;
      }
      const double rsq = norm2(d);
      const Vec3 vr = vel_[i] - vw;
      Vec3 ws{};
      if constexpr (Rotation) ws = radi * omega_[i];
      // A wall is a particle of radius 0 and infinite mass (LAMMPS fix wall/gran: meff = m).
      const detail::ContactOut c =
          detail::contact_force<Friction, Rotation, Ledger>(d, rsq, radi, vr, ws, meff_mass_[i],
                                                            detail::coeffs(p), dt, hist[i]);
      max_ov = std::max(max_ov, radi - h);
      force_[i] += c.force;
      if constexpr (Rotation) torque_[i] -= radi * c.tor;
      reaction -= c.force;
      if (wall.driven) acc.drive_power += dot(c.force, vw);
      if constexpr (Ledger) diss += c.dissipated;
    }
    acc.wall_reaction[wi] = reaction;
  }
  acc.max_overlap = max_ov;
  acc.diss_boundary += diss;
}


template void System::compute_forces<false, false, false>(int, int);
template void System::compute_forces<false, false, true>(int, int);
template void System::compute_forces<false, true, false>(int, int);
template void System::compute_forces<false, true, true>(int, int);
template void System::compute_forces<true, false, false>(int, int);
template void System::compute_forces<true, false, true>(int, int);
template void System::compute_forces<true, true, false>(int, int);
template void System::compute_forces<true, true, true>(int, int);
template void System::wall_forces<false, false, false>(int, std::size_t, std::size_t);
template void System::wall_forces<false, false, true>(int, std::size_t, std::size_t);
template void System::wall_forces<false, true, false>(int, std::size_t, std::size_t);
template void System::wall_forces<false, true, true>(int, std::size_t, std::size_t);
template void System::wall_forces<true, false, false>(int, std::size_t, std::size_t);
template void System::wall_forces<true, false, true>(int, std::size_t, std::size_t);
template void System::wall_forces<true, true, false>(int, std::size_t, std::size_t);
template void System::wall_forces<true, true, true>(int, std::size_t, std::size_t);

}  // namespace rheovane::dem
