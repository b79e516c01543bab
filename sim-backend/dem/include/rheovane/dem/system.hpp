#pragma once
// A DEM system: free grains, rigid bodies of glued grains, analytic walls, a vertical drive, and the
// fixed step sequence that advances them (velocity Verlet as in LAMMPS: half kick, drift, forces at
// the half-step velocity, half kick). The physics inside the force loop is chosen once per run from
// the effects (friction with history, rotations, energy ledger, rolling resistance) as one template
// instantiation, so an effect that is off costs nothing per contact. Watchdogs refuse unsafe runs with a DemRefusal.
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "rheovane/dem/atom_store.hpp"
#include "rheovane/dem/contact_batch.hpp"
#include "rheovane/dem/contact_law.hpp"
#include "rheovane/dem/geometry.hpp"
#include "rheovane/dem/neighbor_list.hpp"
#include "rheovane/dem/refusal.hpp"
#include "rheovane/dem/spin_barrier.hpp"
#include "rheovane/dem/vec3.hpp"

namespace rheovane::dem {

struct Effects {
  bool friction = true;   // tangential spring with history and the Coulomb cap
  bool rotations = true;  // grain spins and contact torques
  bool ledger = true;     // per-contact dissipation bookkeeping (energy ledger)
  // A torque against the grains' relative rolling (ContactParams::mu_roll); needs rotations and friction.
  bool rolling = false;
};

struct Watchdogs {
  double reference_diameter = 1.0;  // overlaps are judged as fractions of this
  double overlap_warn = 0.02;
  double overlap_stop = 0.10;
  // Non-finite positions and velocities are caught every step (they ride on the displacement test).
};

// Contact-law lanes: baseline x86-64 (2 doubles), AVX2 (4), AVX-512 (8).
enum class SimdLevel { baseline, avx2, avx512 };

struct SystemConfig {
  double dt = 5e-4;
  // Refuse when t_c/dt is below this. 8 admits the seed's own dt = 5e-4 at kn = 2e5 (t_c/dt = 9.9).
  double min_steps_per_contact = 8.0;
  Vec3 gravity{0.0, 0.0, -10.0};
  double skin = 0.25;                   // neighbour skin (length units)
  int sort_every = 20;                  // spatial sort every this many rebuilds (0: never)
  // The inner list's skin (System::InnerList) as a fraction of `skin`. It decides what the force loop
  // may skip, never the result: 1 scans every neighbour-list slot every step, with the same bits (the
  // tests check it). 0.1-0.2 measured alike, 0.3+ worse (docs/performance/dem.md).
  double inner_skin_fraction = 0.15;
  int threads = 1;
  // The widest SIMD the contact law may use (the CPU may offer less). Every level gives the same bits
  // (lane by lane the same operations, no FMA); a narrower one is for tests and benchmarks.
  SimdLevel simd = SimdLevel::avx512;
  BoxSpec box{};
  ContactTable contacts{};
  Effects effects{};
  Watchdogs watchdogs{};
};

// Stable-timestep verdict for each contact type present.
struct TimestepCheck {
  std::string contact;  // "grain-grain", "grain-bottom", "grain-wall", "grain-body"
  double kn = 0, meff = 0, t_contact = 0, omega0_dt = 0, steps_per_contact = 0, dt_needed = 0;
  bool ok = true;
};

struct EnergyLedger {
  double injected = 0.0;  // work of the driven plate/container, external forces/torques, placing bodies
  double dissipated_boundary = 0;  // at the bottom plate and container walls
  double dissipated_bulk = 0;      // grain-grain and grain-body contacts
  double energy = 0.0;             // current kinetic + potential + elastic energy
  double energy_start = 0.0;
  // (energy - energy_start) - (injected - dissipated): zero for an exact integrator.
  double residual() const { return (energy - energy_start) - (injected - dissipated_boundary - dissipated_bulk); }
};

struct Snapshot {
  double t = 0.0;
  std::uint64_t step = 0;
  double e_tra_per_grain = 0.0;
  double e_rot_per_grain = 0.0;
  double coordination = 0.0;  // mean number of touching neighbours (grains, bodies, plate, walls) per free grain
  double max_overlap = 0.0;   // largest overlap in the last step, units of the reference diameter
  double drive_z = 0.0;
  EnergyLedger ledger{};
};

// What System::snapshot measures, as flags: a sample computes only what its observables need (the
// contact walk and the energy walk each cost about as much as 50 steps' worth of bookkeeping).
struct SnapshotParts {
  static constexpr unsigned kinetic = 1;   // e_tra_per_grain, e_rot_per_grain
  static constexpr unsigned contacts = 2;  // coordination
  static constexpr unsigned energy = 4;    // ledger.energy (the ledger's counters always come)
  static constexpr unsigned all = 7;
};

class System {
 public:
  explicit System(SystemConfig cfg);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Set-up (before finalize()).
  std::size_t add_grain(Vec3 pos, Vec3 vel, double radius, double mass);
  int add_body(Body body);  // members placed from offsets; returns the body index
  void add_wall(Wall wall);
  // Also valid while running; the phase stays continuous unless `phase` is given.
  void set_drive(double amplitude, double frequency, double phase = std::numeric_limits<double>::quiet_NaN());

  // Checks the timestep against every contact type present (throws DemRefusal naming the contact and
  // the dt it needs), builds the neighbour list and the first forces.
  void finalize();
  std::vector<TimestepCheck> check_timestep() const;
  // Picks the force-loop instantiation for these effects (between runs; finalize() does it once).
  // Turning friction on later starts every contact with zero history.
  void select_effects(Effects effects);

  // Moves body b between runs, a set-up step such as letting the rig's top plate go onto the bed: its
  // reference point, velocity and free axes. The energy this brings in (the body's own once it moves
  // freely; a held body is a wall, outside the system's energy) is booked as injected work, so the
  // ledger keeps balancing across the move.
  void place_body(int b, Vec3 ref, Vec3 vel, std::array<bool, 3> free_translation);

  // Advances `steps` steps. Throws DemRefusal when a watchdog stops the run (state is left as it was at
  // the failing step, so the message can name the grain).
  void run(std::uint64_t steps);

  // Observables.
  double time() const { return t_; }
  std::uint64_t step_count() const { return step_; }
  // Without SnapshotParts::energy, ledger.energy is NaN (not measured); fields of other parts left out are 0.
  Snapshot snapshot(unsigned parts = SnapshotParts::all) const;
  EnergyLedger ledger() const;
  std::size_t grain_count() const { return a_.n_free; }
  std::size_t atom_count() const { return a_.size(); }
  const Body& body(int b) const { return bodies_[b]; }
  Body& body(int b) { return bodies_[b]; }
  std::size_t body_count() const { return bodies_.size(); }
  const Wall& wall(std::size_t w) const { return walls_[w]; }
  std::size_t wall_count() const { return walls_.size(); }
  const Drive& drive() const { return drive_; }
  const SystemConfig& config() const { return cfg_; }
  std::span<const Vec3> positions() const { return a_.pos; }
  std::span<const Vec3> velocities() const { return a_.vel; }
  std::span<const Vec3> spins() const { return a_.omega; }
  std::span<const double> radii() const { return a_.radius; }
  std::span<const std::uint32_t> tags() const { return a_.tag; }
  const std::vector<std::string>& warnings() const { return warnings_; }
  std::uint64_t rebuilds() const { return rebuilds_; }
  // Diagnostics: the most inner-list slots of one row at the last force computation (a row longer than
  // a contact batch holds is evaluated in parts; tests/dem/long_row_test.cpp).
  std::size_t longest_inner_row() const;
  std::size_t memory_bytes() const;
  // Wall height right now (driven and body-attached walls move).
  double wall_z(std::size_t w) const;

  // Step pieces; public only for the template instantiations in step.cpp and force_loop.cpp.
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void run_impl(std::uint64_t steps);

 private:
  void place_body_members(double t);
  void allocate_thread_scratch();
  void rebuild_neighbors(bool allow_sort);
  // rebuild_neighbors in stages, for the step's threads: checks, sort and cells (one thread), rows
  // (NeighborList::build_rows, every thread into parts_), the list itself (one thread).
  void begin_rebuild(bool allow_sort);
  void end_rebuild(std::span<NeighborList::RowPart> parts);
  void spatial_sort();

  // The phases of a step, in the manner of LAMMPS's Verlet::run (step.cpp strings them together with
  // the barriers between them): initial integrate, decide rebuild, build, forces, reduce, final
  // integrate. StepThread is one thread's view of a run, RunShared what its threads share.
  struct StepThread {
    int thread = 0, threads = 1;
    std::size_t grains_begin = 0, grains_end = 0;  // the free grains of this thread's rows
    bool kick_pending = false;  // its grains await their second half kick (deferred into the next drift)
    bool serial() const { return thread == threads - 1; }  // the one doing the serial bookkeeping
  };
  struct RunShared;  // step.cpp
  void prepare_run();
  void sync(const StepThread& st) {
    if (st.threads > 1) barrier_.arrive_and_wait();
  }
  void own_grains(StepThread& st) const;
  void initial_forces(const StepThread& st);
  template <bool Rotation>
  void initial_integrate(StepThread& st);
  void decide_rebuild(RunShared& shared);
  std::string fast_atom_message() const;
  bool build_neighbors(const StepThread& st, RunShared& shared);
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void forces(const StepThread& st);
  template <bool Rotation>
  void collect_ghosts(std::size_t begin, std::size_t end, int thread);
  template <bool Ledger>
  void reduce(bool first_forces, bool overlap_stop);
  void account_energy(bool first_forces);
  template <bool Rotation>
  void final_integrate(StepThread& st, bool deferred);

  // The force loop (force_loop.cpp): inner list, flat scan, gather into lanes, evaluate, scatter.
  struct ForceSums;  // one thread's targets and running sums in the force loop
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void compute_forces(int thread, int nthreads);
  std::size_t scan_inner(int thread, bool friction);
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void gather_rows(ForceSums& fs, std::size_t kept);
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void flush_batch(ForceSums& fs);
  template <bool Friction, bool Rotation, bool Ledger, bool Rolling>
  void wall_forces(int thread, std::size_t begin, std::size_t end);
  // Per wall, the atoms that can touch it before the next neighbour build (wall_loop.cpp).
  struct WallList {
    std::vector<std::uint32_t> atoms;
    double z_at_build = 0.0;  // the wall's height when the list was built
  };
  void build_wall_list(std::size_t w);
  void build_wall_lists();
  void refresh_moved_walls();
  void collect_body_forces();
  void bodies_first_half();
  void bodies_second_half();
  double current_energy() const;
  // fn(i, j, slot, d) for every listed pair, d = x_i - x_j at the minimum image (src/system_walk.hpp).
  template <class Fn>
  void for_each_listed_pair(Fn&& fn) const;
  // fn(wall, i, h) for every atom but the bottom plate's touching a wall, h its distance to it.
  template <class Fn>
  void for_each_wall_contact(Fn&& fn) const;
  double elastic_energy() const;
  double max_overlap_now() const;
  void watchdog_after_forces();
  void refuse_overlap();
  void warn(std::string message);

  SystemConfig cfg_;
  bool finalized_ = false;
  // Written every step by the thread doing the serial bookkeeping: kept off the cache lines of the
  // read-mostly members around them, which every thread reads every step (false sharing costs
  // ~0.25 us a line on a 2-vCPU VM).
  alignas(64) double t_ = 0.0;
  std::uint64_t step_ = 0;
  std::uint64_t rebuilds_ = 0;
  std::uint64_t rebuilds_since_sort_ = 0;
  alignas(64) Drive drive_{};

  AtomStore a_;  // per-atom columns (free grains first, then body members)
  std::vector<Body> bodies_;
  std::vector<Wall> walls_;

  NeighborList nl_;
  std::vector<NeighborList::RowPart> parts_;  // per thread, for parallel neighbour builds
  std::vector<std::uint32_t> renumber_, perm_;
  std::vector<std::uint32_t> sort_count_;  // spatial-sort scratch (no allocation once grown)

  // Per-thread scratch: force/torque buffers for threads > 0, and reductions (padded).
  struct alignas(64) ThreadAcc {
    double max_overlap = 0.0;
    double max_disp2 = 0.0;
    double max_v2 = 0.0;
    double diss_boundary = 0.0;
    double diss_bulk = 0.0;
    double drive_power = 0.0;  // force on grains from driven walls, dotted with the wall velocity
    std::vector<Vec3> wall_reaction;  // per wall
  };
  std::vector<ThreadAcc> acc_;
  SpinBarrier barrier_;
  // Inner list: per thread, the slots of its rows whose pair was within radsum + inner skin (or held
  // history) when it was built, with the periodic shift premultiplied. Rebuilt when an atom has moved
  // more than half the inner skin since; slots outside it cannot touch, so the force loop skips them
  // without changing a bit of the result (the slot order inside a row is kept).
  // The slots are structure-of-arrays columns, so the scan reads them in lanes (inner_list.cpp).
  struct alignas(64) InnerList {  // per thread; aligned so that threads never share its cache lines
    std::vector<std::uint32_t> row;  // [i - begin], size rows + 1
    std::vector<std::uint32_t> s, j, i;  // neighbour-list slot, partner, row atom
    std::vector<double> sx, sy, rs;      // periodic shift, radius sum
    // nl_.held of each slot, in slot order: the gather writes both, the scan reads this one in lanes.
    std::vector<std::uint8_t> held;
    void reserve_slots(std::size_t n);  // at least n entries in every slot column (grown, never shrunk)
    std::size_t bytes() const;
  };
  void build_inner(int thread, std::size_t begin, std::size_t end);
  void balance_rows(int nthreads);

  // The force engine's state (force_loop.cpp): what the force loop keeps between steps and threads.
  struct ForceEngine {
    // Per-thread ghost sums (threads > 1): force and torque on atoms of other threads' rows.
    std::vector<std::vector<Vec3>> thread_force, thread_torque;
    std::vector<detail::ContactBatch> batch;  // per-thread gathered contacts
    // The contact law's packed parameters per ordered pair of atom classes (ContactLaw::pack).
    std::vector<double> law_params;
    std::size_t law_param_count = 0;
    std::vector<std::vector<std::uint32_t>> sel;  // per-thread kept inner slots
    SimdLevel simd = SimdLevel::baseline;  // what the CPU and cfg_.simd allow, chosen at finalize
    std::vector<InnerList> inner;
    alignas(64) bool inner_stale = true;  // the serial bookkeeping writes these (see t_)
    double inner_skin = 0.0;
    double inner_travel = 0.0;  // sum of dt * max |v| of free grains since the inner list was built
    // Rows of the half list each thread owns in the force loop: [row_split[t], row_split[t + 1])
    // (aligned: the members above are written every step). Split by estimated work (candidate and
    // touching pairs), not by row count: the dense bottom of a bed holds three times the contacts per
    // row of its top, and body rows hold few.
    alignas(64) std::vector<std::size_t> row_split;
    std::vector<double> row_weight;
    std::vector<WallList> wall_lists;  // per wall
  };
  ForceEngine fe_;

  alignas(64) EnergyLedger ledger_{};  // serial bookkeeping, as t_
  double power_in_prev_ = 0.0;
  double max_overlap_last_ = 0.0;
  std::uint64_t overlap_warnings_ = 0;
  std::vector<std::string> warnings_;
  std::string stop_reason_;

  using RunFn = void (System::*)(std::uint64_t);
  alignas(64) RunFn run_fn_ = nullptr;
};

}  // namespace rheovane::dem
