// The fixed step sequence (no physics in it) and the force loops it calls, instantiated once per
// combination of effects. Threads split rows of the half neighbour list by estimated work; each adds
// straight into the sums of its own rows' atoms and into a ghost buffer for the others, collected in
// a fixed order, so a run is reproducible for a given thread count and bitwise identical run to run
// on one thread.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "rheovane/dem/contact_batch.hpp"
#include "contact_kernel.hpp"
#include "rheovane/dem/system.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace rheovane::dem {
namespace {

inline void split(std::size_t n, int t, int nt, std::size_t& begin, std::size_t& end) {
  begin = n * static_cast<std::size_t>(t) / static_cast<std::size_t>(nt);
  end = n * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(nt);
}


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
  const double reach_extra = 0.15 * cfg_.skin;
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

template <bool Friction, bool Rotation, bool Ledger>
void System::run_impl(std::uint64_t steps) {
  // Four barriers per step (spinning ones: see spin_barrier.hpp). Each thread owns the same range of
  // free grains (drift, kicks) in every phase and the atoms of its rows (forces, ghost sums, walls), so
  // phases on the same range need no barrier between them.
  const int T = cfg_.threads;
  const double dt = cfg_.dt;
  const double half_skin2 = 0.25 * cfg_.skin * cfg_.skin;
  const bool first_forces = steps == 0;
  // Shared by the threads, written by one: on a cache line of its own.
  struct alignas(64) PaddedFlag {
    bool value = false;
  } stop_flag, rebuild_flag;
  bool& stop = stop_flag.value;
  bool& rebuild = rebuild_flag.value;  // a neighbour build is under way (begun by the serial thread)
  // Inner skin: 0.15 of the neighbour skin (0.1-0.2 measured alike under callgrind, 0.3+ worse);
  // rebuilt after every neighbour build and when grains may have moved half of it. It stays valid from
  // one run() to the next: free grains only move inside a run, and body members' displacement is
  // measured every step (select_effects marks it stale).
  inner_skin_ = 0.15 * cfg_.skin;
  const double half_inner2 = 0.2401 * inner_skin_ * inner_skin_;  // (0.49 inner skin)^2: a margin for rounding
  if (inner_.size() != static_cast<std::size_t>(T) || pos_at_inner_.size() != pos_.size()) {
    inner_.resize(static_cast<std::size_t>(T));
    pos_at_inner_.resize(pos_.size());
    inner_stale_ = true;
  }
  if (inner_stale_) inner_travel_ = 0.0;
  if (row_split_.size() != static_cast<std::size_t>(T) + 1) balance_rows(T);
  barrier_.reset(T);
#pragma omp parallel num_threads(T) if (T > 1)
  {
    int thread = 0;
#ifdef _OPENMP
    thread = omp_get_thread_num();
#endif
    ThreadAcc& acc = acc_[thread];
    const std::size_t n = pos_.size();
    std::size_t b = 0, e = 0, ab = 0, ae = 0;
    // Each thread integrates the free grains of its own rows, so a grain's data stays in one core's
    // cache through the whole step; only row-boundary neighbours are read across (the split moves
    // only at a neighbour build, between this step's drift and its second kick).
    auto own_grains = [&] {
      b = std::min(row_split_[static_cast<std::size_t>(thread)], n_free_);
      e = std::min(row_split_[static_cast<std::size_t>(thread) + 1], n_free_);
    };
    split(n, thread, T, ab, ae);
    const std::uint64_t todo = first_forces ? 1 : steps;
    bool kick_pending = false;  // per thread: this thread's grains await their second half kick
    for (std::uint64_t step = 0; step < todo; ++step) {
      if (first_forces) {
        const Vec3 g = cfg_.gravity;
        for (std::size_t i = ab; i < ae; ++i) {
          force_[i] = i < n_free_ ? mass_[i] * g : Vec3{};
          torque_[i] = {};
        }
        if (T > 1) barrier_.arrive_and_wait();
      } else {
        // 1. Half kick and drift of free grains (their force sum restarts from gravity here);
        //    displacement since the last build. The previous step's second half kick, when it was
        //    deferred, is applied first in the same pass (the same operations in the same order, one
        //    trip through the arrays instead of two).
        double max_d2 = 0.0, max_v2 = 0.0;
        const Vec3 g = cfg_.gravity;
        own_grains();
        auto kick_drift = [&]<bool SecondKickFirst>() {
          Vec3* __restrict const xs = pos_.data();
          Vec3* __restrict const vs = vel_.data();
          Vec3* __restrict const fs = force_.data();
          Vec3* __restrict const ws = omega_.data();
          Vec3* __restrict const ts = torque_.data();
          const Vec3* __restrict const x0 = pos_at_build_.data();
          const double* __restrict const im = inv_mass_.data();
          const double* __restrict const ii = inv_inertia_.data();
          const double* __restrict const ms = mass_.data();
          double md2 = 0.0, mv2 = 0.0;
          for (std::size_t i = b; i < e; ++i) {
            const double s = 0.5 * dt * im[i];
            Vec3 vi = vs[i];
            if constexpr (SecondKickFirst) vi += s * fs[i];
            vi += s * fs[i];
            vs[i] = vi;
            xs[i] += dt * vi;
            fs[i] = ms[i] * g;
            if constexpr (Rotation) {
              const double sr = 0.5 * dt * ii[i];
              Vec3 wi = ws[i];
              if constexpr (SecondKickFirst) wi += sr * ts[i];
              wi += sr * ts[i];
              ws[i] = wi;
              ts[i] = {};
            }
            const double d2 = norm2(xs[i] - x0[i]);
            const double v2 = norm2(vi);
            if (d2 > md2 || std::isnan(d2)) md2 = d2;
            if (v2 > mv2 || std::isnan(v2)) mv2 = v2;
          }
          max_d2 = md2;
          max_v2 = mv2;
        };
        if (kick_pending) kick_drift.template operator()<true>();
        else kick_drift.template operator()<false>();
        kick_pending = false;
        acc.max_disp2 = max_d2;
        acc.max_v2 = max_v2;
        if (T > 1) barrier_.arrive_and_wait();
        // 2. Bodies, time, the neighbour list (one thread: the last, whose rows hold the body members,
        //    so their data is already in its cache); body members' forces restart at zero.
        if (thread == T - 1) {
          bodies_first_half();
          t_ += dt;
          ++step_;
          place_body_members(t_);
          double d2 = 0.0, v2 = 0.0, i2 = 0.0;
          for (const ThreadAcc& a : acc_) {
            if (a.max_disp2 > d2 || std::isnan(a.max_disp2)) d2 = a.max_disp2;
            if (a.max_v2 > v2 || std::isnan(a.max_v2)) v2 = a.max_v2;
          }
          // A free grain moved exactly dt |v| in this step's drift, so the sum of dt * max |v| bounds
          // every free grain's path since the inner list was built; body members are measured.
          inner_travel_ += dt * std::sqrt(v2);
          for (std::size_t k = n_free_; k < n; ++k) {
            force_[k] = {};
            torque_[k] = {};
            const double dk = norm2(pos_[k] - pos_at_build_[k]);
            if (dk > d2 || std::isnan(dk)) d2 = dk;
            i2 = std::max(i2, norm2(pos_[k] - pos_at_inner_[k]));
            const double vk = norm2(vel_[k]);
            if (vk > v2 || std::isnan(vk)) v2 = vk;
          }
          try {
            if (!(v2 * dt * dt < half_skin2)) {
              std::size_t worst = 0;
              double wv = -1.0;
              for (std::size_t k = 0; k < n; ++k) {
                const double vk = norm2(vel_[k]);
                if (vk > wv || std::isnan(vk)) { wv = vk; worst = k; }
              }
              std::ostringstream os;
              os << "atom " << tag_[worst] << (worst < n_free_ ? " (grain)" : " (body member)") << " moves |v|*dt = "
                 << std::sqrt(wv) * dt << " per step at step " << step_ << " (t = " << t_
                 << "), more than half the neighbour skin (" << 0.5 * cfg_.skin
                 << "): contacts could be missed. Lower dt, the driving (F, A*f) or enlarge [dem] skin.";
              stop_reason_ = os.str();
            } else if (!(d2 < half_skin2)) {
              begin_rebuild(true);
              rebuild = true;
              inner_stale_ = true;
            } else if (!(std::max(inner_travel_ * inner_travel_, i2) < half_inner2)) {
              inner_stale_ = true;  // NaN displacements reach the neighbour build above first
            }
            if (inner_stale_) inner_travel_ = 0.0;
          } catch (const DemRefusal& ex) {
            stop_reason_ = ex.what();
          }
          stop = !stop_reason_.empty();
        }
        if (T > 1) barrier_.arrive_and_wait();
        if (stop) break;
        if (rebuild) {
          // 2b. Every thread builds the neighbour rows of its atoms; the last one assembles the list.
          nl_.build_rows(row_split_[static_cast<std::size_t>(thread)], row_split_[static_cast<std::size_t>(thread) + 1],
                         parts_[static_cast<std::size_t>(thread)]);
          if (T > 1) barrier_.arrive_and_wait();
          if (thread == T - 1) {
            try {
              end_rebuild(parts_);
              balance_rows(T);
            } catch (const DemRefusal& ex) {
              stop_reason_ = ex.what();
              stop = true;
            }
            rebuild = false;
          }
          if (T > 1) barrier_.arrive_and_wait();
          if (stop) break;
        }
      }
      // 3. Contact forces; then each thread's rows collect the other threads' ghost contributions
      //    (zeroing them for the next step) and the wall forces.
      compute_forces<Friction, Rotation, Ledger>(thread, T);
      if (T > 1) barrier_.arrive_and_wait();
      const std::size_t rb = row_split_[static_cast<std::size_t>(thread)];
      const std::size_t re = row_split_[static_cast<std::size_t>(thread) + 1];
      if (T > 1) {
        for (int t = 0; t < T; ++t) {
          if (t == thread) continue;
          Vec3* const gf = thread_force_[t].data();
          Vec3* const gt = thread_torque_[t].data();
          for (std::size_t i = rb; i < re; ++i) {
            force_[i] += gf[i];
            gf[i] = {};
            if constexpr (Rotation) {
              torque_[i] += gt[i];
              gt[i] = {};
            }
          }
        }
      }
      wall_forces<Friction, Rotation, Ledger>(thread, rb, re);
      if (T > 1) barrier_.arrive_and_wait();
      // 4. Bodies' forces and second half kick, watchdogs, ledger (the last thread). Every thread reads the
      //    overlap watchdog's verdict from the same maxima, so the others go on to the second half
      //    kick of their grains without waiting for this bookkeeping (no barrier after it).
      const bool overlap_stop = !(max_overlap_now() <= cfg_.watchdogs.overlap_stop * cfg_.watchdogs.reference_diameter);
      if (thread == T - 1) {
        inner_stale_ = false;  // every thread rebuilt its rows in compute_forces if it was stale
        collect_body_forces();
        if (!first_forces) bodies_second_half();
        watchdog_after_forces();
        if (Ledger && !overlap_stop) {
          // Power put in by the driven plate/container and by external forces, trapezoid in time.
          double p_in = 0.0;
          for (const ThreadAcc& a : acc_) p_in += a.drive_power;
          for (const Body& body : bodies_) {
            if (body.driven) {
              for (std::size_t k = 0; k < body.size(); ++k) p_in -= dot(force_[body.first + k], vel_[body.first + k]);
            } else if (body.moves_freely()) {
              p_in += dot(body.external_force, body.vel) + body.external_torque * body.omega;
            }
          }
          if (!first_forces) ledger_.injected += 0.5 * dt * (power_in_prev_ + p_in);
          power_in_prev_ = p_in;
          for (ThreadAcc& a : acc_) {
            if (!first_forces) {
              ledger_.dissipated_boundary += a.diss_boundary;
              ledger_.dissipated_bulk += a.diss_bulk;
            }
            a.diss_boundary = a.diss_bulk = 0.0;
          }
        }
      }
      if (overlap_stop) break;
      // 5. Second half kick of this thread's free grains (their sums were collected by this thread in 3);
      //    deferred into the next step's first pass unless this is the run's last step.
      if (!first_forces && step + 1 < todo) {
        kick_pending = true;
      } else if (!first_forces) {
        own_grains();
        for (std::size_t i = b; i < e; ++i) {
          vel_[i] += (0.5 * dt * inv_mass_[i]) * force_[i];
          if constexpr (Rotation) omega_[i] += (0.5 * dt * inv_inertia_[i]) * torque_[i];
        }
      }
    }
  }
}

double System::max_overlap_now() const {
  double ov = 0.0;
  for (const ThreadAcc& a : acc_) ov = std::max(ov, a.max_overlap);
  return ov;
}

void System::watchdog_after_forces() {
  const double ov = max_overlap_now();
  max_overlap_last_ = ov;
  const double dref = cfg_.watchdogs.reference_diameter;
  if (!(ov <= cfg_.watchdogs.overlap_stop * dref)) {
    refuse_overlap();
    return;
  }
  if (ov > cfg_.watchdogs.overlap_warn * dref) {
    if (overlap_warnings_++ < 5) {
      std::ostringstream os;
      os << "step " << step_ << " (t = " << t_ << "): maximum overlap " << ov / dref << " d exceeds "
         << cfg_.watchdogs.overlap_warn << " d (contacts too soft for the load, or too fast)";
      warn(os.str());
    }
  }
}

void System::refuse_overlap() {
  // Find the worst contact to name it (rare path).
  double worst = -1.0;
  std::string who;
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    for (std::uint32_t s = nl_.row_start[i]; s < nl_.row_start[i + 1]; ++s) {
      const std::uint32_t j = nl_.partner[s];
      const Vec3 d{pos_[i].x - pos_[j].x + nl_.shift_x(s), pos_[i].y - pos_[j].y + nl_.shift_y(s), pos_[i].z - pos_[j].z};
      const double ov = radius_[i] + radius_[j] - std::sqrt(norm2(d));
      if (ov > worst || std::isnan(ov)) {
        worst = ov;
        who = "atoms " + std::to_string(tag_[i]) + " and " + std::to_string(tag_[j]);
      }
    }
  }
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    for (std::size_t i = 0; i < pos_.size(); ++i) {
      if (cls_[i] == static_cast<std::uint8_t>(AtomClass::bottom)) continue;
      Vec3 d;
      double h = 0.0;
      if (!detail::wall_contact_vector(walls_[w], wall_z(w), pos_[i], radius_[i], d, h)) continue;
      if (radius_[i] - h > worst) {
        worst = radius_[i] - h;
        who = "grain " + std::to_string(tag_[i]) + " and wall '" + walls_[w].name + "'";
      }
    }
  }
  std::ostringstream os;
  os << "overlap of " << who << " is " << worst / cfg_.watchdogs.reference_diameter << " d at step " << step_
     << " (t = " << t_ << "), above the stop threshold " << cfg_.watchdogs.overlap_stop
     << " d: the contacts are too soft for this load or the grains started inside each other. Stiffen the contact "
        "(higher e), reduce the load, or fix the initial positions.";
  stop_reason_ = os.str();
}

double System::current_energy() const {
  double e = 0.0;
  const Vec3 g = cfg_.gravity;
  for (std::size_t i = 0; i < n_free_; ++i) {
    e += 0.5 * mass_[i] * norm2(vel_[i]) - mass_[i] * dot(g, pos_[i]);
    if (cfg_.effects.rotations) e += 0.5 / inv_inertia_[i] * norm2(omega_[i]);
  }
  for (const Body& b : bodies_) {
    if (b.driven || !b.moves_freely()) continue;
    e += 0.5 * b.mass * norm2(b.vel) + 0.5 * b.inertia_z * b.omega * b.omega;
    if (b.gravity) e -= b.mass * dot(g, b.ref);
  }
  // Elastic energy of pair and wall springs.
  const ContactTable& ct = cfg_.contacts;
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    for (std::uint32_t s = nl_.row_start[i]; s < nl_.row_start[i + 1]; ++s) {
      const std::uint32_t j = nl_.partner[s];
      const Vec3 d{pos_[i].x - pos_[j].x + nl_.shift_x(s), pos_[i].y - pos_[j].y + nl_.shift_y(s), pos_[i].z - pos_[j].z};
      // Touching as the force loop defines it; the square root only for pairs that touch.
      const double rs = radius_[i] + radius_[j], r2 = norm2(d);
      if (r2 >= rs * rs) continue;
      const double ov = rs - std::sqrt(r2);
      const ContactParams& p = ct.of(cls_[i], cls_[j]);
      e += 0.5 * p.kn * ov * ov;
      if (cfg_.effects.friction) e += 0.5 * p.kt * norm2(nl_.shear[s]);
    }
  }
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    for (std::size_t i = 0; i < pos_.size(); ++i) {
      if (cls_[i] == static_cast<std::uint8_t>(AtomClass::bottom)) continue;
      Vec3 d;
      double h = 0.0;
      if (!detail::wall_contact_vector(walls_[w], wall_z(w), pos_[i], radius_[i], d, h)) continue;
      e += 0.5 * ct.wall.kn * (radius_[i] - h) * (radius_[i] - h);
      if (cfg_.effects.friction) e += 0.5 * ct.wall.kt * norm2(wall_shear_[w * pos_.size() + i]);
    }
  }
  return e;
}

EnergyLedger System::ledger() const {
  EnergyLedger l = ledger_;
  l.energy = current_energy();
  return l;
}

Snapshot System::snapshot() const {
  Snapshot s;
  s.t = t_;
  s.step = step_;
  s.drive_z = drive_.z(t_);
  s.max_overlap = max_overlap_last_ / cfg_.watchdogs.reference_diameter;
  double etra = 0.0, erot = 0.0;
  for (std::size_t i = 0; i < n_free_; ++i) {
    etra += 0.5 * mass_[i] * norm2(vel_[i]);
    erot += 0.5 / inv_inertia_[i] * norm2(omega_[i]);
  }
  std::size_t contacts = 0;
  for (std::size_t i = 0; i < pos_.size(); ++i) {
    for (std::uint32_t k = nl_.row_start[i]; k < nl_.row_start[i + 1]; ++k) {
      const std::uint32_t j = nl_.partner[k];
      const Vec3 d{pos_[i].x - pos_[j].x + nl_.shift_x(k), pos_[i].y - pos_[j].y + nl_.shift_y(k), pos_[i].z - pos_[j].z};
      const double rs = radius_[i] + radius_[j];
      if (norm2(d) >= rs * rs) continue;
      contacts += (i < n_free_ ? 1u : 0u) + (j < n_free_ ? 1u : 0u);
    }
  }
  if (n_free_ > 0) {
    const auto n = static_cast<double>(n_free_);
    s.e_tra_per_grain = etra / n;
    s.e_rot_per_grain = erot / n;
    s.coordination = static_cast<double>(contacts) / n;
  }
  s.ledger = ledger();
  return s;
}

template void System::run_impl<false, false, false>(std::uint64_t);
template void System::run_impl<false, false, true>(std::uint64_t);
template void System::run_impl<false, true, false>(std::uint64_t);
template void System::run_impl<false, true, true>(std::uint64_t);
template void System::run_impl<true, false, false>(std::uint64_t);
template void System::run_impl<true, false, true>(std::uint64_t);
template void System::run_impl<true, true, false>(std::uint64_t);
template void System::run_impl<true, true, true>(std::uint64_t);

}  // namespace rheovane::dem
