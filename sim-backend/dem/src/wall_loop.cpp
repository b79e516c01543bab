// The grain-wall contacts of one step: per wall, the candidate list kept between neighbour builds, and
// the contacts of a thread's rows gathered into the pair loop's batch columns, so that the same
// contact law runs in SIMD lanes, then scattered in candidate order (every sum formed as in a walk over
// the candidates one at a time, so the bits are those of the scalar loop).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "contact_kernel.hpp"
#include "contact_lanes.hpp"
#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/system.hpp"

namespace rheovane::dem {
namespace {

using detail::ContactLaw;

// One wall's pass over a thread's candidates: gathers each touching grain (and each grain whose
// contact broke this step, for its lost spring energy) into the batch, evaluates a chunk at a time,
// and adds the results in candidate order.
struct WallPass {
  using C = detail::ContactBatch;
  const Vec3 *x, *v, *w;
  const double *rad, *mm, *inv_inertia;
  Vec3 *force, *torque, *hist;
  detail::ContactBatch* b;
  ContactLaw law;
  ContactLaw::Packed packed;
  SimdLevel simd;
  double dt;
  double mu_roll;       // the walls' rolling resistance (a wall does not spin: R* and I* are the grain's)
  Vec3 vw;              // the wall's velocity
  bool driven = false;  // moves with the drive: its power on the grains is booked
  std::size_t n = 0;    // entries gathered
  Vec3 reaction{};
  double drive_power = 0.0, diss = 0.0, max_ov = 0.0;

  // Grain i touches the wall: d its contact vector, h its distance.
  template <bool Friction, bool Rotation, bool Rolling>
  void touching(std::uint32_t i, const Vec3& d, double h) {
    const double radi = rad[i];
    max_ov = std::max(max_ov, radi - h);
    const Vec3 vr = v[i] - vw;
    Vec3 ws{};
    if constexpr (Rotation) ws = radi * w[i];
    // A wall is a particle of radius 0 and infinite mass (LAMMPS fix wall/gran: meff = m).
    put(i, 0, d, norm2(d), radi, vr, ws, mm[i], Friction ? hist[i] : Vec3{});
    if constexpr (Rolling) {
      const std::size_t e = n - 1;
      b->col(C::ox)[e] = w[i].x;
      b->col(C::oy)[e] = w[i].y;
      b->col(C::oz)[e] = w[i].z;
      b->col(C::roll_arm)[e] = mu_roll * radi;
      b->col(C::roll_visc)[e] = detail::kRollCoreFraction / (dt * inv_inertia[i]);
    }
  }

  // Grain i no longer touches the wall but still held history: LAMMPS zeroes it; its spring energy
  // is lost. The entry keeps the ledger's order; its lanes' results are discarded.
  template <bool Ledger>
  void broken(std::uint32_t i) {
    if constexpr (Ledger) b->broken_energy[n] = law.history_energy(hist[i]);
    hist[i] = Vec3{};
    put(i, C::kBroken, {0.0, 0.0, 1.0}, 1.0, 0.0, {}, {}, 1.0, {});
  }

  void put(std::uint32_t i, std::uint8_t flags, const Vec3& d, double rsq, double radsum, const Vec3& vr,
           const Vec3& ws, double meff, const Vec3& sh) {
    const std::size_t e = n++;
    b->flags[e] = flags;
    b->j[e] = i;
    b->col(C::dx)[e] = d.x;
    b->col(C::dy)[e] = d.y;
    b->col(C::dz)[e] = d.z;
    b->col(C::rsq)[e] = rsq;
    b->col(C::radsum)[e] = radsum;
    b->col(C::vx)[e] = vr.x;
    b->col(C::vy)[e] = vr.y;
    b->col(C::vz)[e] = vr.z;
    b->col(C::wx)[e] = ws.x;
    b->col(C::wy)[e] = ws.y;
    b->col(C::wz)[e] = ws.z;
    b->col(C::meff)[e] = meff;
    b->col(C::shx)[e] = sh.x;
    b->col(C::shy)[e] = sh.y;
    b->col(C::shz)[e] = sh.z;
    for (std::size_t k = 0; k < ContactLaw::kParams; ++k) b->col(C::params + k)[e] = packed[k];
  }

  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void flush() {
    if (n == 0) return;
    detail::evaluate_contacts<Friction, Rotation, Ledger, Rolling>(simd, *b, n, dt);
    const double *bfx = b->col(C::fx), *bfy = b->col(C::fy), *bfz = b->col(C::fz);
    const double *btx = b->col(C::tx), *bty = b->col(C::ty), *btz = b->col(C::tz);
    const double *bsx = b->col(C::shx), *bsy = b->col(C::shy), *bsz = b->col(C::shz);
    const double *bmx = b->col(C::mx), *bmy = b->col(C::my), *bmz = b->col(C::mz);
    const double* bdiss = b->col(C::dissipated);
    for (std::size_t e = 0; e < n; ++e) {
      if ((b->flags[e] & C::kBroken) != 0) {
        if constexpr (Ledger) diss += b->broken_energy[e];
        continue;
      }
      const std::uint32_t i = b->j[e];
      const Vec3 f{bfx[e], bfy[e], bfz[e]};
      if constexpr (Friction) hist[i] = {bsx[e], bsy[e], bsz[e]};
      force[i] += f;
      if constexpr (Rotation) torque[i] -= rad[i] * Vec3{btx[e], bty[e], btz[e]};
      if constexpr (Rolling) torque[i] += Vec3{bmx[e], bmy[e], bmz[e]};
      reaction -= f;
      if (driven) drive_power += dot(f, vw);
      if constexpr (Ledger) diss += bdiss[e];
    }
    n = 0;
  }
};

}  // namespace

// The atoms (but the bottom plate's) within radius + skin of wall w now, or holding history with it,
// in atom order. Until the next neighbour build no atom moves half the skin, and until the wall has
// moved half the skin along its normal (refresh_moved_walls) no other atom can reach it, so its
// history stays zero and skipping it changes no bit.
void System::build_wall_list(std::size_t w) {
  WallList& list = fe_.wall_lists[w];
  list.atoms.clear();
  const Wall& wall = walls_[w];
  const double zw = wall_z(w);
  const std::size_t n = a_.size();
  const Vec3* const hist = a_.wall_shear.data() + w * n;
  for (std::size_t i = 0; i < n; ++i) {
    if (a_.cls[i] == static_cast<std::uint8_t>(AtomClass::bottom)) continue;
    Vec3 d;
    double h = 0.0;
    const bool near = detail::wall_contact_vector(wall, zw, a_.pos[i], a_.radius[i] + cfg_.skin, d, h);
    if (near || norm2(hist[i]) != 0.0) list.atoms.push_back(static_cast<std::uint32_t>(i));
  }
  list.z_at_build = zw;
}

void System::build_wall_lists() {
  fe_.wall_lists.resize(walls_.size());
  for (std::size_t w = 0; w < walls_.size(); ++w) build_wall_list(w);
}

// A cylinder's distance to a grain does not depend on its height; the other walls' change at most by
// their own displacement.
void System::refresh_moved_walls() {
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    if (walls_[w].shape == WallShape::cylinder) continue;
    if (!(std::fabs(wall_z(w) - fe_.wall_lists[w].z_at_build) < 0.5 * cfg_.skin)) build_wall_list(w);
  }
}

template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void System::wall_forces(int thread, std::size_t begin, std::size_t end) {
  ThreadAcc& acc = acc_[thread];
  for (Vec3& r : acc.wall_reaction) r = {};
  acc.drive_power = 0.0;
  if (walls_.empty()) return;
  // Walls act on free grains and on body members (a glued block on an incline), not on the driven plate.
  const std::size_t n = a_.pos.size();
  detail::ContactBatch& batch = fe_.batch[thread];
  batch.ensure(fe_.law_param_count);
  WallPass pass{a_.pos.data(),   a_.vel.data(),    a_.omega.data(),
                a_.radius.data(), a_.meff_mass.data(), a_.inv_inertia.data(),
                a_.force.data(), a_.torque.data(),  nullptr,
                &batch,          ContactLaw::of(cfg_.contacts.wall), ContactLaw::pack(cfg_.contacts.wall),
                fe_.simd,        cfg_.dt,          cfg_.contacts.wall.mu_roll, {}};
  pass.max_ov = acc.max_overlap;
  for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
    const Wall& wall = walls_[wi];
    const double zw = wall_z(wi);
    pass.vw = {};
    if (wall.driven) pass.vw.z = drive_.v(t_);
    if (wall.body >= 0) pass.vw = {0.0, 0.0, bodies_[wall.body].vel.z};
    pass.driven = wall.driven;
    pass.reaction = {};
    pass.hist = a_.wall_shear.data() + wi * n;
    // Only the wall's candidates can touch it (see build_wall_list); they are in atom order, so the
    // sums are formed as in a walk over every atom.
    const std::vector<std::uint32_t>& cand = fe_.wall_lists[wi].atoms;
    const auto first = std::lower_bound(cand.begin(), cand.end(), begin);
    const auto last = std::lower_bound(first, cand.end(), end);
    for (auto it = first; it != last; ++it) {
      const std::uint32_t i = *it;
      Vec3 d;
      double h = 0.0;
      if (detail::wall_contact_vector(wall, zw, a_.pos[i], a_.radius[i], d, h)) {
        pass.touching<Friction, Rotation, Rolling>(i, d, h);
      } else if constexpr (Friction) {
        // A history of zero would add +0 to the ledger's sum: only a held one needs an entry.
        if (norm2(pass.hist[i]) != 0.0) pass.broken<Ledger>(i); else pass.hist[i] = Vec3{};
      }
      if (pass.n == detail::kContactChunk) pass.flush<Friction, Rotation, Ledger, Rolling>();
    }
    pass.flush<Friction, Rotation, Ledger, Rolling>();
    acc.wall_reaction[wi] = pass.reaction;
  }
  acc.drive_power = pass.drive_power;  // one running sum over the walls, as before
  acc.max_overlap = pass.max_ov;
  acc.diss_boundary += pass.diss;
}

template void System::wall_forces<false, false, false, false>(int, std::size_t, std::size_t);
template void System::wall_forces<false, false, true, false>(int, std::size_t, std::size_t);
template void System::wall_forces<false, true, false, false>(int, std::size_t, std::size_t);
template void System::wall_forces<false, true, true, false>(int, std::size_t, std::size_t);
template void System::wall_forces<true, false, false, false>(int, std::size_t, std::size_t);
template void System::wall_forces<true, false, true, false>(int, std::size_t, std::size_t);
template void System::wall_forces<true, true, false, false>(int, std::size_t, std::size_t);
template void System::wall_forces<true, true, true, false>(int, std::size_t, std::size_t);
// A rolling resistance acts on spins through friction's contacts: only with both.
template void System::wall_forces<true, true, false, true>(int, std::size_t, std::size_t);
template void System::wall_forces<true, true, true, true>(int, std::size_t, std::size_t);

}  // namespace rheovane::dem
