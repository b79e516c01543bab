// The fixed step sequence (no physics in it: the force loop is force_loop.cpp), instantiated once per
// combination of effects, and its watchdogs. Threads own ranges of rows (see balance_rows); ghost
// sums are collected in a fixed order, so a run is reproducible for a given thread count and bitwise
// identical run to run on one thread.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "rheovane/dem/kick_drift.hpp"
#include "rheovane/dem/system.hpp"
#include "system_walk.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace rheovane::dem {
namespace {

inline void split(std::size_t n, int t, int nt, std::size_t& begin, std::size_t& end) {
  begin = n * static_cast<std::size_t>(t) / static_cast<std::size_t>(nt);
  end = n * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(nt);
}

}  // namespace

// Shared by the threads of a run; the flags are written by the serial thread, each on its own line.
struct System::RunShared {
  alignas(64) bool stop = false;
  alignas(64) bool rebuild = false;  // a neighbour build is under way (begun by the serial thread)
  double half_skin2 = 0.0;           // (skin / 2)^2: the neighbour list's displacement bound
  double half_inner2 = 0.0;          // the inner list's
  bool first_forces = false;         // run(0): forces only, nothing moves
};

// The step, in the manner of LAMMPS's Verlet::run. Each phase is a function; the barriers between
// them (spinning ones: see spin_barrier.hpp) are here, where they can be seen. Each thread owns the
// same range of free grains (drift, kicks) in every phase and the atoms of its rows (forces, ghost
// sums, walls), so phases on the same range need no barrier between them.
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void System::run_impl(std::uint64_t steps) {
  RunShared shared;
  shared.first_forces = steps == 0;
  shared.half_skin2 = 0.25 * cfg_.skin * cfg_.skin;
  prepare_run();
  shared.half_inner2 = 0.2401 * fe_.inner_skin * fe_.inner_skin;  // (0.49 inner skin)^2: a margin for rounding
  const int T = cfg_.threads;
#pragma omp parallel num_threads(T) if (T > 1)
  {
    StepThread st;
    st.threads = T;
#ifdef _OPENMP
    st.thread = omp_get_thread_num();
#endif
    const std::uint64_t step_count = shared.first_forces ? 1 : steps;
    for (std::uint64_t step = 0; step < step_count; ++step) {
      if (shared.first_forces) {
        initial_forces(st);
        sync(st);
      } else {
        initial_integrate<Rotation>(st);  // (the previous step's deferred second half kick first)
        sync(st);
        if (st.serial()) decide_rebuild(shared);
        sync(st);
        if (shared.stop) break;
        if (shared.rebuild && !build_neighbors(st, shared)) break;
      }
      forces<Friction, Rotation, Ledger, Rolling>(st);  // two phases: pairs, then ghost sums and walls
      sync(st);
      // Every thread reads the overlap watchdog's verdict from the same maxima, so the others go on to
      // their second half kick without waiting for the serial bookkeeping (no barrier after it).
      const bool overlap_stop = !(max_overlap_now() <= cfg_.watchdogs.overlap_stop * cfg_.watchdogs.reference_diameter);
      if (st.serial()) reduce<Ledger>(shared.first_forces, overlap_stop);
      if (overlap_stop) break;
      if (!shared.first_forces) final_integrate<Rotation>(st, step + 1 < step_count);
    }
  }
}

// The inner list (see SystemConfig::inner_skin_fraction) is rebuilt after every neighbour build and
// when grains may have moved half of its skin. It stays valid from one run() to the next: free grains
// only move inside a run, and body members' displacement is measured every step (select_effects marks
// it stale).
void System::prepare_run() {
  const auto T = static_cast<std::size_t>(cfg_.threads);
  fe_.inner_skin = cfg_.inner_skin_fraction * cfg_.skin;
  if (fe_.inner.size() != T || a_.pos_at_inner.size() != a_.size()) {
    fe_.inner.resize(T);
    a_.pos_at_inner.resize(a_.size());
    fe_.inner_stale = true;
  }
  if (fe_.inner_stale) fe_.inner_travel = 0.0;
  if (fe_.row_split.size() != T + 1) balance_rows(cfg_.threads);
  refresh_moved_walls();  // set_drive may have moved a wall between runs
  barrier_.reset(cfg_.threads);
}

// Each thread integrates the free grains of its own rows, so a grain's data stays in one core's cache
// through the whole step; only row-boundary neighbours are read across (the split moves only at a
// neighbour build, between this step's drift and its second kick).
void System::own_grains(StepThread& st) const {
  st.grains_begin = std::min(fe_.row_split[static_cast<std::size_t>(st.thread)], a_.n_free);
  st.grains_end = std::min(fe_.row_split[static_cast<std::size_t>(st.thread) + 1], a_.n_free);
}

// run(0): the force sums start from gravity (free grains) and zero (body members).
void System::initial_forces(const StepThread& st) {
  std::size_t ab = 0, ae = 0;
  split(a_.size(), st.thread, st.threads, ab, ae);
  const Vec3 g = cfg_.gravity;
  for (std::size_t i = ab; i < ae; ++i) {
    a_.force[i] = i < a_.n_free ? a_.mass[i] * g : Vec3{};
    a_.torque[i] = {};
  }
}


// 1. Initial integrate: half kick and drift of this thread's free grains (their force sum restarts
//    from gravity here), and the largest displacement since the last build and speed. The previous
//    step's second half kick, when it was deferred, is applied first in the same pass (the same
//    operations in the same order, one trip through the arrays instead of two).
template <bool Rotation>
void System::initial_integrate(StepThread& st) {
  own_grains(st);
  detail::KickDrift k{cfg_.dt, cfg_.gravity, a_.pos.data(), a_.vel.data(), a_.force.data(), a_.omega.data(),
              a_.torque.data(), a_.pos_at_build.data(), a_.inv_mass.data(), a_.inv_inertia.data(), a_.mass.data()};
  if (st.kick_pending) detail::kick_drift<true, Rotation>(fe_.simd != SimdLevel::baseline, k, st.grains_begin, st.grains_end);
  else detail::kick_drift<false, Rotation>(fe_.simd != SimdLevel::baseline, k, st.grains_begin, st.grains_end);
  st.kick_pending = false;
  ThreadAcc& acc = acc_[st.thread];
  acc.max_disp2 = k.md2;
  acc.max_v2 = k.mv2;
}

// 2. Decide rebuild (the serial thread: the last, whose rows hold the body members, so their data is
//    already in its cache): bodies' first half, time, body members placed (their forces restart at
//    zero), and whether the neighbour list or only the inner list must be rebuilt.
void System::decide_rebuild(RunShared& shared) {
  const double dt = cfg_.dt;
  bodies_first_half();
  t_ += dt;
  ++step_;
  place_body_members(t_);
  double d2 = 0.0, v2 = 0.0, i2 = 0.0;
  for (const ThreadAcc& a : acc_) {
    if (a.max_disp2 > d2 || std::isnan(a.max_disp2)) d2 = a.max_disp2;
    if (a.max_v2 > v2 || std::isnan(a.max_v2)) v2 = a.max_v2;
  }
  // A free grain moved exactly dt |v| in this step's drift, so the sum of dt * max |v| bounds every
  // free grain's path since the inner list was built; body members are measured.
  fe_.inner_travel += dt * std::sqrt(v2);
  for (std::size_t k = a_.n_free; k < a_.size(); ++k) {
    a_.force[k] = {};
    a_.torque[k] = {};
    const double dk = norm2(a_.pos[k] - a_.pos_at_build[k]);
    if (dk > d2 || std::isnan(dk)) d2 = dk;
    i2 = std::max(i2, norm2(a_.pos[k] - a_.pos_at_inner[k]));
    const double vk = norm2(a_.vel[k]);
    if (vk > v2 || std::isnan(vk)) v2 = vk;
  }
  try {
    if (!(v2 * dt * dt < shared.half_skin2)) {
      stop_reason_ = fast_atom_message();
    } else if (!(d2 < shared.half_skin2)) {
      begin_rebuild(true);
      shared.rebuild = true;
      fe_.inner_stale = true;
    } else if (!(std::max(fe_.inner_travel * fe_.inner_travel, i2) < shared.half_inner2)) {
      fe_.inner_stale = true;  // NaN displacements reach the neighbour build above first
    }
    if (fe_.inner_stale) fe_.inner_travel = 0.0;
    if (!shared.rebuild) refresh_moved_walls();  // a build makes new wall lists itself
  } catch (const DemRefusal& ex) {
    stop_reason_ = ex.what();
  }
  shared.stop = !stop_reason_.empty();
}

std::string System::fast_atom_message() const {
  std::size_t worst = 0;
  double wv = -1.0;
  for (std::size_t k = 0; k < a_.size(); ++k) {
    const double vk = norm2(a_.vel[k]);
    if (vk > wv || std::isnan(vk)) { wv = vk; worst = k; }
  }
  std::ostringstream os;
  os << "atom " << a_.tag[worst] << (worst < a_.n_free ? " (grain)" : " (body member)") << " moves |v|*dt = "
     << std::sqrt(wv) * cfg_.dt << " per step at step " << step_ << " (t = " << t_
     << "), more than half the neighbour skin (" << 0.5 * cfg_.skin
     << "): contacts could be missed. Lower dt, the driving (F, A*f) or enlarge [dem] skin.";
  return os.str();
}

// 3. Build: every thread builds the neighbour rows of its atoms; the serial thread assembles the list
//    and splits the rows anew. False when the run must stop (an atom drifted too far).
bool System::build_neighbors(const StepThread& st, RunShared& shared) {
  const auto t = static_cast<std::size_t>(st.thread);
  nl_.build_rows(fe_.row_split[t], fe_.row_split[t + 1], parts_[t]);
  sync(st);
  if (st.serial()) {
    try {
      end_rebuild(parts_);
      balance_rows(st.threads);
    } catch (const DemRefusal& ex) {
      stop_reason_ = ex.what();
      shared.stop = true;
    }
    shared.rebuild = false;
  }
  sync(st);
  return !shared.stop;
}

// 4. Forces: contact forces of this thread's rows; then (after a barrier) its rows collect the other
//    threads' ghost contributions, zeroing them for the next step, and the wall forces.
template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
void System::forces(const StepThread& st) {
  compute_forces<Friction, Rotation, Ledger, Rolling>(st.thread, st.threads);
  sync(st);
  const std::size_t rb = fe_.row_split[static_cast<std::size_t>(st.thread)];
  const std::size_t re = fe_.row_split[static_cast<std::size_t>(st.thread) + 1];
  if (st.threads > 1) collect_ghosts<Rotation>(rb, re, st.thread);
  wall_forces<Friction, Rotation, Ledger, Rolling>(st.thread, rb, re);
}

template <bool Rotation>
void System::collect_ghosts(std::size_t begin, std::size_t end, int thread) {
  for (int t = 0; t < cfg_.threads; ++t) {
    if (t == thread) continue;
    Vec3* const gf = fe_.thread_force[t].data();
    Vec3* const gt = fe_.thread_torque[t].data();
    for (std::size_t i = begin; i < end; ++i) {
      a_.force[i] += gf[i];
      gf[i] = {};
      if constexpr (Rotation) {
        a_.torque[i] += gt[i];
        gt[i] = {};
      }
    }
  }
}

// 5. Reduce (the serial thread): bodies' forces and second half kick, watchdogs, the ledger.
template <bool Ledger>
void System::reduce(bool first_forces, bool overlap_stop) {
  fe_.inner_stale = false;  // every thread rebuilt its rows in compute_forces if it was stale
  collect_body_forces();
  if (!first_forces) bodies_second_half();
  watchdog_after_forces();
  if (Ledger && !overlap_stop) account_energy(first_forces);
}

// Power put in by the driven plate/container and by external forces (trapezoid in time), and the
// energy the threads' contacts dissipated this step.
void System::account_energy(bool first_forces) {
  double p_in = 0.0;
  for (const ThreadAcc& a : acc_) p_in += a.drive_power;
  for (const Body& body : bodies_) {
    if (body.driven) {
      for (std::size_t k = 0; k < body.size(); ++k) p_in -= dot(a_.force[body.first + k], a_.vel[body.first + k]);
    } else if (body.moves_freely()) {
      p_in += dot(body.external_force, body.vel) + body.external_torque * body.omega;
    }
  }
  if (!first_forces) ledger_.injected += 0.5 * cfg_.dt * (power_in_prev_ + p_in);
  power_in_prev_ = p_in;
  for (ThreadAcc& a : acc_) {
    if (!first_forces) {
      ledger_.dissipated_boundary += a.diss_boundary;
      ledger_.dissipated_bulk += a.diss_bulk;
    }
    a.diss_boundary = a.diss_bulk = 0.0;
  }
}

// 6. Final integrate: the second half kick of this thread's free grains (their sums were collected by
//    this thread in 4), deferred into the next step's initial integrate unless this is the last step.
template <bool Rotation>
void System::final_integrate(StepThread& st, bool deferred) {
  if (deferred) {
    st.kick_pending = true;
    return;
  }
  own_grains(st);
  const double dt = cfg_.dt;
  for (std::size_t i = st.grains_begin; i < st.grains_end; ++i) {
    a_.vel[i] += (0.5 * dt * a_.inv_mass[i]) * a_.force[i];
    if constexpr (Rotation) a_.omega[i] += (0.5 * dt * a_.inv_inertia[i]) * a_.torque[i];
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
  for_each_listed_pair([&](std::size_t i, std::uint32_t j, std::uint32_t, const Vec3& d) {
    const double ov = a_.radius[i] + a_.radius[j] - std::sqrt(norm2(d));
    if (ov > worst || std::isnan(ov)) {
      worst = ov;
      who = "atoms " + std::to_string(a_.tag[i]) + " and " + std::to_string(a_.tag[j]);
    }
  });
  for_each_wall_contact([&](std::size_t w, std::size_t i, double h) {
    if (a_.radius[i] - h > worst) {
      worst = a_.radius[i] - h;
      who = "grain " + std::to_string(a_.tag[i]) + " and wall '" + walls_[w].name + "'";
    }
  });
  std::ostringstream os;
  os << "overlap of " << who << " is " << worst / cfg_.watchdogs.reference_diameter << " d at step " << step_
     << " (t = " << t_ << "), above the stop threshold " << cfg_.watchdogs.overlap_stop
     << " d: the contacts are too soft for this load or the grains started inside each other. Stiffen the contact "
        "(higher e), reduce the load, or fix the initial positions.";
  stop_reason_ = os.str();
}


template void System::run_impl<false, false, false, false>(std::uint64_t);
template void System::run_impl<false, false, true, false>(std::uint64_t);
template void System::run_impl<false, true, false, false>(std::uint64_t);
template void System::run_impl<false, true, true, false>(std::uint64_t);
template void System::run_impl<true, false, false, false>(std::uint64_t);
template void System::run_impl<true, false, true, false>(std::uint64_t);
template void System::run_impl<true, true, false, false>(std::uint64_t);
template void System::run_impl<true, true, true, false>(std::uint64_t);
// A rolling resistance acts on spins through friction's contacts: only with both.
template void System::run_impl<true, true, false, true>(std::uint64_t);
template void System::run_impl<true, true, true, true>(std::uint64_t);

}  // namespace rheovane::dem
