// The fixed step sequence (no physics in it: the force loop is force_loop.cpp), instantiated once per
// combination of effects, and its watchdogs. Threads own ranges of rows (see balance_rows); ghost
// sums are collected in a fixed order, so a run is reproducible for a given thread count and bitwise
// identical run to run on one thread.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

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
  // The inner list (see kInnerSkinFraction) is rebuilt after every neighbour build and when grains
  // may have moved half of its skin. It stays valid from one run() to the next: free grains only
  // move inside a run, and body members' displacement is measured every step (select_effects marks
  // it stale).
  inner_skin_ = kInnerSkinFraction * cfg_.skin;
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
    const std::uint64_t step_count = first_forces ? 1 : steps;
    bool kick_pending = false;  // per thread: this thread's grains await their second half kick
    for (std::uint64_t step = 0; step < step_count; ++step) {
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
      if (!first_forces && step + 1 < step_count) {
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
  for_each_listed_pair([&](std::size_t i, std::uint32_t j, std::uint32_t, const Vec3& d) {
    const double ov = radius_[i] + radius_[j] - std::sqrt(norm2(d));
    if (ov > worst || std::isnan(ov)) {
      worst = ov;
      who = "atoms " + std::to_string(tag_[i]) + " and " + std::to_string(tag_[j]);
    }
  });
  for_each_wall_contact([&](std::size_t w, std::size_t i, double h) {
    if (radius_[i] - h > worst) {
      worst = radius_[i] - h;
      who = "grain " + std::to_string(tag_[i]) + " and wall '" + walls_[w].name + "'";
    }
  });
  std::ostringstream os;
  os << "overlap of " << who << " is " << worst / cfg_.watchdogs.reference_diameter << " d at step " << step_
     << " (t = " << t_ << "), above the stop threshold " << cfg_.watchdogs.overlap_stop
     << " d: the contacts are too soft for this load or the grains started inside each other. Stiffen the contact "
        "(higher e), reduce the load, or fix the initial positions.";
  stop_reason_ = os.str();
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
