// What the step measures between runs: the system's energy (kinetic, rotational, potential, elastic
// springs), the ledger with it, and the snapshot of observables (coordination, energies per grain).
#include <cmath>
#include <limits>

#include "rheovane/dem/system.hpp"
#include "system_walk.hpp"

namespace rheovane::dem {

double System::current_energy() const {
  double e = 0.0;
  const Vec3 g = cfg_.gravity;
  for (std::size_t i = 0; i < a_.n_free; ++i) {
    e += 0.5 * a_.mass[i] * norm2(a_.vel[i]) - a_.mass[i] * dot(g, a_.pos[i]);
    if (cfg_.effects.rotations) e += 0.5 / a_.inv_inertia[i] * norm2(a_.omega[i]);
  }
  for (const Body& b : bodies_) {
    if (b.driven || !b.moves_freely()) continue;
    e += 0.5 * b.mass * norm2(b.vel) + 0.5 * b.inertia_z * b.omega * b.omega;
    if (b.gravity) e -= b.mass * dot(g, b.ref);
  }
  // Elastic energy of pair and wall springs.
  const ContactTable& ct = cfg_.contacts;
  for_each_listed_pair([&](std::size_t i, std::uint32_t j, std::uint32_t s, const Vec3& d) {
    // Touching as the force loop defines it; the square root only for pairs that touch.
    const double rs = a_.radius[i] + a_.radius[j], r2 = norm2(d);
    if (r2 >= rs * rs) return;
    const double ov = rs - std::sqrt(r2);
    const ContactParams& p = ct.of(a_.cls[i], a_.cls[j]);
    e += 0.5 * p.kn * ov * ov;
    if (cfg_.effects.friction) e += 0.5 * p.kt * norm2(nl_.shear[s]);
  });
  for_each_wall_contact([&](std::size_t w, std::size_t i, double h) {
    e += 0.5 * ct.wall.kn * (a_.radius[i] - h) * (a_.radius[i] - h);
    if (cfg_.effects.friction) e += 0.5 * ct.wall.kt * norm2(a_.wall_shear[w * a_.pos.size() + i]);
  });
  return e;
}

EnergyLedger System::ledger() const {
  EnergyLedger l = ledger_;
  l.energy = current_energy();
  return l;
}

Snapshot System::snapshot(unsigned parts) const {
  Snapshot s;
  s.t = t_;
  s.step = step_;
  s.drive_z = drive_.z(t_);
  s.max_overlap = max_overlap_last_ / cfg_.watchdogs.reference_diameter;
  const auto n = static_cast<double>(a_.n_free);
  if ((parts & SnapshotParts::kinetic) && a_.n_free > 0) {
    double etra = 0.0, erot = 0.0;
    for (std::size_t i = 0; i < a_.n_free; ++i) {
      etra += 0.5 * a_.mass[i] * norm2(a_.vel[i]);
      erot += 0.5 / a_.inv_inertia[i] * norm2(a_.omega[i]);
    }
    s.e_tra_per_grain = etra / n;
    s.e_rot_per_grain = erot / n;
  }
  if ((parts & SnapshotParts::contacts) && a_.n_free > 0) {
    std::size_t contacts = 0;
    for_each_listed_pair([&](std::size_t i, std::uint32_t j, std::uint32_t, const Vec3& d) {
      const double rs = a_.radius[i] + a_.radius[j];
      if (norm2(d) >= rs * rs) return;
      contacts += (i < a_.n_free ? 1u : 0u) + (j < a_.n_free ? 1u : 0u);
    });
    s.coordination = static_cast<double>(contacts) / n;
  }
  if (parts & SnapshotParts::energy) {
    s.ledger = ledger();
  } else {
    s.ledger = ledger_;
    s.ledger.energy = std::numeric_limits<double>::quiet_NaN();
  }
  return s;
}

}  // namespace rheovane::dem
