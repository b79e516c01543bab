// Set-up, neighbour maintenance and bodies of a DEM system. The per-step
// sequence is in step.cpp, the force loop in force_loop.cpp, the energy and snapshots in energy.cpp.
#include "rheovane/dem/system.hpp"

#include "contact_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace rheovane::dem {
namespace {

SimdLevel cpu_simd() {
#if defined(__x86_64__) && defined(__GNUC__)
  // Byte and word masks (BW) for the inner list's build; every AVX-512 CPU but Xeon Phi has them.
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw")) {
    return SimdLevel::avx512;
  }
  if (__builtin_cpu_supports("avx2")) return SimdLevel::avx2;
#endif
  return SimdLevel::baseline;
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

}  // namespace

System::System(SystemConfig cfg) : cfg_(std::move(cfg)) {
  if (!(cfg_.dt > 0.0) || !std::isfinite(cfg_.dt)) throw DemRefusal("dt must be a positive number, got " + fmt(cfg_.dt));
  if (!(cfg_.skin > 0.0)) throw DemRefusal("the neighbour skin must be > 0, got " + fmt(cfg_.skin));
  cfg_.threads = std::max(1, cfg_.threads);
}

System::~System() = default;

std::size_t System::add_grain(Vec3 pos, Vec3 vel, double radius, double mass) {
  if (finalized_) throw DemRefusal("add_grain after finalize()");
  if (!(radius > 0.0) || !(mass > 0.0) || !finite(pos) || !finite(vel)) {
    throw DemRefusal("grain " + std::to_string(a_.n_free) + " needs a finite position and velocity and radius, mass > 0");
  }
  a_.pos.push_back(pos);
  a_.vel.push_back(vel);
  a_.radius.push_back(radius);
  a_.mass.push_back(mass);
  return a_.n_free++;
}

int System::add_body(Body body) {
  if (finalized_) throw DemRefusal("add_body after finalize()");
  if (!(body.mass > 0.0)) throw DemRefusal("body '" + body.name + "' needs a mass > 0");
  if (body.free_rotation_z && !(body.inertia_z > 0.0)) throw DemRefusal("body '" + body.name + "' needs inertia_z > 0");
  body.z_rest = body.ref.z;
  bodies_.push_back(std::move(body));
  return static_cast<int>(bodies_.size() - 1);
}

void System::add_wall(Wall wall) {
  if (finalized_) throw DemRefusal("add_wall after finalize()");
  if (wall.body >= static_cast<int>(bodies_.size())) throw DemRefusal("wall '" + wall.name + "' names an unknown body");
  walls_.push_back(std::move(wall));
}

void System::set_drive(double amplitude, double frequency, double phase) {
  if (!std::isfinite(amplitude) || !std::isfinite(frequency) || amplitude < 0.0 || frequency < 0.0) {
    throw DemRefusal("drive amplitude and frequency must be finite and >= 0 (got A = " + fmt(amplitude) +
                     ", f = " + fmt(frequency) + ")");
  }
  drive_.set(amplitude, frequency, t_, phase);
}

double System::wall_z(std::size_t w) const {
  const Wall& wl = walls_[w];
  if (wl.body >= 0) return bodies_[wl.body].ref.z + wl.z0;
  return wl.z0 + (wl.driven ? drive_.z(t_) : 0.0);
}

void System::place_body(int b, Vec3 ref, Vec3 vel, std::array<bool, 3> free_translation) {
  if (b < 0 || static_cast<std::size_t>(b) >= bodies_.size()) {
    throw DemRefusal("place_body: no body " + std::to_string(b) + " (" + std::to_string(bodies_.size()) + " bodies)");
  }
  const bool book = finalized_ && cfg_.effects.ledger;
  const double before = book ? current_energy() : 0.0;
  Body& body = bodies_[static_cast<std::size_t>(b)];
  body.ref = ref;
  body.vel = vel;
  body.free_translation = free_translation;
  place_body_members(t_);
  if (book) ledger_.injected += current_energy() - before;
}

void System::place_body_members(double t) {
  for (Body& b : bodies_) {
    if (b.driven) {
      b.ref.z = b.z_rest + drive_.z(t);
      b.vel = {0.0, 0.0, drive_.v(t)};
    }
    const double c = std::cos(b.angle), s = std::sin(b.angle);
    for (std::size_t k = 0; k < b.size(); ++k) {
      const Vec3& o = b.offsets[k];
      const Vec3 r{c * o.x - s * o.y, s * o.x + c * o.y, o.z};
      const std::size_t a = b.first + k;
      a_.pos[a] = b.ref + r;
      a_.vel[a] = b.vel + Vec3{-b.omega * r.y, b.omega * r.x, 0.0};
      a_.omega[a] = {0.0, 0.0, b.omega};
    }
  }
}

std::vector<TimestepCheck> System::check_timestep() const {
  std::vector<TimestepCheck> out;
  const ContactTable& ct = cfg_.contacts;
  double m_grain = 0.0;
  for (std::size_t i = 0; i < a_.n_free; ++i) m_grain = m_grain == 0.0 ? a_.mass[i] : std::min(m_grain, a_.mass[i]);
  if (a_.n_free == 0) return out;
  auto add = [&](const std::string& name, const ContactParams& p, double meff) {
    TimestepCheck c;
    c.contact = name;
    c.kn = p.kn;
    c.meff = meff;
    c.t_contact = contact_time(p.kn, p.gamma_n, meff);
    c.omega0_dt = natural_frequency(p.kn, meff) * cfg_.dt;
    c.steps_per_contact = c.t_contact / cfg_.dt;
    // Largest dt meeting both rules.
    const double dt_stability = 2.0 / natural_frequency(p.kn, meff);
    const double dt_resolution = std::isfinite(c.t_contact) ? c.t_contact / cfg_.min_steps_per_contact
                                                            : dt_stability;
    c.dt_needed = std::min(dt_stability, dt_resolution);
    c.ok = c.omega0_dt < 2.0 && c.steps_per_contact >= cfg_.min_steps_per_contact * (1.0 - 1e-9);
    out.push_back(c);
  };
  add("grain-grain", ct.of(0, 0), m_grain / 2.0);
  bool has_bottom = false, has_body = false;
  for (const Body& b : bodies_) {
    if (b.member_class == AtomClass::bottom) has_bottom = true;
    if (b.member_class == AtomClass::body && !b.offsets.empty()) has_body = true;
  }
  // Plate grains keep their own mass in meff (as LAMMPS fix move does); body grains use the body mass.
  if (has_bottom) {
    double mp = 0.0;
    for (const Body& b : bodies_) if (b.member_class == AtomClass::bottom) mp = b.member_mass;
    add("grain-bottom", ct.of(0, 1), m_grain * mp / (m_grain + mp));
  }
  if (has_body) {
    double mb = 1e300;
    for (const Body& b : bodies_) if (b.member_class == AtomClass::body && !b.offsets.empty()) mb = std::min(mb, b.mass);
    add("grain-body", ct.of(0, 2), m_grain * mb / (m_grain + mb));
  }
  if (!walls_.empty()) add("grain-wall", ct.wall, m_grain);
  return out;
}

void System::finalize() {
  if (finalized_) return;
  // Members of bodies follow the free grains.
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    Body& body = bodies_[b];
    body.first = a_.pos.size();
    for (std::size_t k = 0; k < body.size(); ++k) {
      a_.pos.push_back({});
      a_.vel.push_back({});
      a_.radius.push_back(body.member_radius);
      a_.mass.push_back(body.member_mass);
    }
  }
  const std::size_t n = a_.pos.size();
  a_.force.assign(n, {});
  a_.torque.assign(n, {});
  a_.omega.assign(n, {});
  a_.inv_mass.resize(n);
  a_.inv_inertia.resize(n);
  a_.meff_mass.resize(n);
  a_.cls.assign(n, static_cast<std::uint8_t>(AtomClass::grain));
  a_.body_of.assign(n, -1);
  a_.tag.resize(n);
  std::iota(a_.tag.begin(), a_.tag.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    a_.inv_mass[i] = 1.0 / a_.mass[i];
    a_.inv_inertia[i] = 1.0 / (0.4 * a_.mass[i] * a_.radius[i] * a_.radius[i]);
    a_.meff_mass[i] = a_.mass[i];
  }
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const Body& body = bodies_[b];
    for (std::size_t k = 0; k < body.size(); ++k) {
      const std::size_t a = body.first + k;
      a_.cls[a] = static_cast<std::uint8_t>(body.member_class);
      a_.body_of[a] = static_cast<std::int32_t>(b);
      // LAMMPS: fix rigid members count with the body's mass, fix move grains with their own.
      a_.meff_mass[a] = body.member_class == AtomClass::bottom ? body.member_mass : body.mass;
    }
  }
  a_.wall_shear.assign(walls_.size() * n, {});

  std::ostringstream refused;
  for (const TimestepCheck& c : check_timestep()) {
    if (c.ok) continue;
    refused << c.contact << " contact (kn = " << fmt(c.kn) << ", meff = " << fmt(c.meff)
            << ", t_c = " << fmt(c.t_contact) << "): omega0*dt = " << fmt(c.omega0_dt) << " (must be < 2), t_c/dt = "
            << fmt(c.steps_per_contact) << " (minimum " << fmt(cfg_.min_steps_per_contact)
            << "); it needs dt <= " << fmt(c.dt_needed) << ". ";
  }
  if (!refused.str().empty()) {
    throw DemRefusal("timestep dt = " + fmt(cfg_.dt) + " refused: " + refused.str() +
                     "Lower dt (or set dt = \"auto\"), or lower the restitution coefficient.");
  }

  allocate_thread_scratch();
  place_body_members(t_);
  rebuild_neighbors(false);
  finalized_ = true;

  select_effects(cfg_.effects);
  run(0);  // first forces, and the ledger's starting energy
  ledger_.energy_start = current_energy();
  ledger_.energy = ledger_.energy_start;
}

// Per-thread accumulators, ghost sums and force-loop scratch, and the contact law's packed table.
void System::allocate_thread_scratch() {
  const int T = cfg_.threads;
  acc_.assign(static_cast<std::size_t>(T), ThreadAcc{});
  for (ThreadAcc& a : acc_) a.wall_reaction.assign(walls_.size(), {});
  fe_.thread_force.assign(static_cast<std::size_t>(T), {});
  fe_.thread_torque.assign(static_cast<std::size_t>(T), {});
  fe_.batch.assign(static_cast<std::size_t>(T), detail::ContactBatch{});
  parts_.assign(static_cast<std::size_t>(T), NeighborList::RowPart{});
  fe_.sel.assign(static_cast<std::size_t>(T), std::vector<std::uint32_t>(64));
  fe_.simd = std::min(cfg_.simd, cpu_simd());
  nl_.avx512 = fe_.simd == SimdLevel::avx512;
  fe_.law_param_count = detail::ContactLaw::kParams;
  fe_.law_params.clear();
  for (const ContactParams& p : cfg_.contacts.pair) {
    const detail::ContactLaw::Packed packed = detail::ContactLaw::pack(p);
    fe_.law_params.insert(fe_.law_params.end(), packed.begin(), packed.end());
  }
  const std::size_t n = a_.size();
  for (int t = 0; t < T && T > 1; ++t) {
    fe_.thread_force[t].assign(n, {});
    fe_.thread_torque[t].assign(n, {});
  }
}

void System::select_effects(Effects e) {
  // One instantiation per combination of effects, chosen once for the whole run.
  if (e.rolling && !(e.friction && e.rotations)) {
    throw DemRefusal("a rolling resistance acts on the grains' spins at their frictional contacts: it needs "
                     "effects.rotations and effects.friction on (or set contact.mu_roll = 0)");
  }
  const int key = (e.friction ? 4 : 0) | (e.rotations ? 2 : 0) | (e.ledger ? 1 : 0);
  static constexpr RunFn table[8] = {
      &System::run_impl<false, false, false, false>, &System::run_impl<false, false, true, false>,
      &System::run_impl<false, true, false, false>,  &System::run_impl<false, true, true, false>,
      &System::run_impl<true, false, false, false>,  &System::run_impl<true, false, true, false>,
      &System::run_impl<true, true, false, false>,   &System::run_impl<true, true, true, false>};
  static constexpr RunFn rolling[2] = {&System::run_impl<true, true, false, true>, &System::run_impl<true, true, true, true>};
  if (e.friction && !cfg_.effects.friction) {
    std::fill(nl_.shear.begin(), nl_.shear.end(), Vec3{});
    std::fill(nl_.held.begin(), nl_.held.end(), 0);
    std::fill(a_.wall_shear.begin(), a_.wall_shear.end(), Vec3{});
  }
  if (!e.rotations) std::fill(a_.omega.begin(), a_.omega.begin() + static_cast<std::ptrdiff_t>(a_.n_free), Vec3{});
  cfg_.effects = e;
  run_fn_ = e.rolling ? rolling[e.ledger ? 1 : 0] : table[key];
  fe_.inner_stale = true;  // which slots hold history decides what the inner list must keep
}

void System::run(std::uint64_t steps) {
  if (!finalized_) throw DemRefusal("run() before finalize()");
  stop_reason_.clear();
  (this->*run_fn_)(steps);
  if (!stop_reason_.empty()) throw DemRefusal(stop_reason_);
}

void System::rebuild_neighbors(bool allow_sort) {
  begin_rebuild(allow_sort);
  nl_.build_rows(0, a_.pos.size(), parts_[0]);
  end_rebuild(std::span<NeighborList::RowPart>(parts_.data(), 1));
}

void System::begin_rebuild(bool allow_sort) {
  for (std::size_t i = 0; i < a_.pos.size(); ++i) {
    if (!finite(a_.pos[i]) || !finite(a_.vel[i])) {
      std::ostringstream os;
      os << "non-finite position or velocity of atom " << a_.tag[i] << " at step " << step_ << " (t = " << t_
         << "): the run diverged; lower dt or the driving";
      throw DemRefusal(os.str());
    }
  }
  bool sorted = false;
  if (allow_sort && cfg_.sort_every > 0 && ++rebuilds_since_sort_ >= static_cast<std::uint64_t>(cfg_.sort_every)) {
    spatial_sort();
    rebuilds_since_sort_ = 0;
    sorted = true;
  }
  nl_.prepare(a_.pos, a_.radius, a_.body_of, cfg_.box, cfg_.skin, cfg_.effects.friction,
              sorted ? std::span<const std::uint32_t>(renumber_) : std::span<const std::uint32_t>());
}

void System::end_rebuild(std::span<NeighborList::RowPart> parts) {
  nl_.assemble(parts);
  a_.pos_at_build = a_.pos;
  build_wall_lists();
  ++rebuilds_;
}

void System::spatial_sort() {
  // Free grains in cell order (from the last build's binning): neighbours then sit close in memory.
  const auto cells = nl_.cell_of();
  if (cells.size() != a_.pos.size() || a_.n_free < 2) return;
  const std::size_t n = a_.pos.size();
  std::vector<std::uint32_t>& count = sort_count_;
  count.assign(nl_.cell_count() + 1, 0);
  for (std::size_t i = 0; i < a_.n_free; ++i) ++count[cells[i] + 1];
  for (std::size_t c = 0; c + 1 < count.size(); ++c) count[c + 1] += count[c];
  perm_.resize(n);
  for (std::size_t i = 0; i < a_.n_free; ++i) perm_[count[cells[i]]++] = static_cast<std::uint32_t>(i);
  for (std::size_t i = a_.n_free; i < n; ++i) perm_[i] = static_cast<std::uint32_t>(i);
  renumber_.resize(n);
  for (std::size_t k = 0; k < n; ++k) renumber_[perm_[k]] = static_cast<std::uint32_t>(k);
  a_.permute_grains(std::span<const std::uint32_t>(perm_.data(), a_.n_free));
}

void System::collect_body_forces() {
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    Body& body = bodies_[b];
    Vec3 f = body.external_force;
    if (body.gravity) f += body.mass * cfg_.gravity;
    double tz = body.external_torque;
    for (std::size_t k = 0; k < body.size(); ++k) {
      const std::size_t a = body.first + k;
      f += a_.force[a];
      const Vec3 r = a_.pos[a] - body.ref;
      tz += r.x * a_.force[a].y - r.y * a_.force[a].x + a_.torque[a].z;
    }
    for (std::size_t w = 0; w < walls_.size(); ++w) {
      if (walls_[w].body != static_cast<int>(b)) continue;
      for (const ThreadAcc& a : acc_) f += a.wall_reaction[w];
    }
    body.force = f;
    body.torque = tz;
  }
}

void System::bodies_first_half() {
  const double dt = cfg_.dt;
  for (Body& b : bodies_) {
    if (b.driven) continue;  // placed from the drive
    for (int d = 0; d < 3; ++d) {
      if (!b.free_translation[d]) continue;
      double& v = d == 0 ? b.vel.x : d == 1 ? b.vel.y : b.vel.z;
      double& x = d == 0 ? b.ref.x : d == 1 ? b.ref.y : b.ref.z;
      const double f = d == 0 ? b.force.x : d == 1 ? b.force.y : b.force.z;
      v += 0.5 * dt * f / b.mass;
      x += dt * v;
    }
    if (b.free_rotation_z) {
      b.omega += 0.5 * dt * b.torque / b.inertia_z;
      b.angle += dt * b.omega;
    }
  }
}

void System::bodies_second_half() {
  const double dt = cfg_.dt;
  for (Body& b : bodies_) {
    if (b.driven) continue;
    if (b.free_translation[0]) b.vel.x += 0.5 * dt * b.force.x / b.mass;
    if (b.free_translation[1]) b.vel.y += 0.5 * dt * b.force.y / b.mass;
    if (b.free_translation[2]) b.vel.z += 0.5 * dt * b.force.z / b.mass;
    if (b.free_rotation_z) b.omega += 0.5 * dt * b.torque / b.inertia_z;
    if (!b.moves_freely()) continue;
    const double c = std::cos(b.angle), s = std::sin(b.angle);
    for (std::size_t k = 0; k < b.size(); ++k) {
      const Vec3& o = b.offsets[k];
      const Vec3 r{c * o.x - s * o.y, s * o.x + c * o.y, o.z};
      const std::size_t a = b.first + k;
      a_.vel[a] = b.vel + Vec3{-b.omega * r.y, b.omega * r.x, 0.0};
      a_.omega[a] = {0.0, 0.0, b.omega};
    }
  }
}

void System::warn(std::string message) {
  if (warnings_.size() < 20) warnings_.push_back(std::move(message));
}

std::size_t System::memory_bytes() const {
  std::size_t b = a_.bytes() + nl_.bytes();
  for (const auto& v : fe_.thread_force) b += v.capacity() * sizeof(Vec3);
  for (const auto& v : fe_.thread_torque) b += v.capacity() * sizeof(Vec3);
  // The force loop's per-thread lists and scratch.
  b += fe_.row_weight.capacity() * sizeof(double);
  for (const InnerList& in : fe_.inner) b += in.bytes();
  for (const auto& v : fe_.sel) b += v.capacity() * 4;
  for (const detail::ContactBatch& cb : fe_.batch) b += cb.bytes();
  for (const NeighborList::RowPart& p : parts_) b += NeighborList::bytes(p);
  for (const WallList& w : fe_.wall_lists) b += w.atoms.capacity() * 4;
  b += (sort_count_.capacity() + perm_.capacity() + renumber_.capacity()) * 4;
  return b;
}

}  // namespace rheovane::dem
