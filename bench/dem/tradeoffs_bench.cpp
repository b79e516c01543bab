// Measures every accuracy/time trade-off of the DEM and prints markdown tables (docs/performance/dem.md):
//   contact   e error and seed-box cost against steps per contact
//   effects   cost of each effect combination on the settled seed box (the saving of switching one off)
//   probe     probe-velocity standard error against trajectory length and wall time
//   rig       rig-scene cost per simulated second against grain count
//   memory    bytes per grain
//   observables  cost of the ledger and of sampling each observable every 0.05 t0, driven seed box
//   seedsweep the seed's probe velocity against f/f1, short trajectories
// Usage: dem_tradeoffs_bench [contact|effects|probe|rig|memory|observables|seedsweep|all] (each takes seconds).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

#include "rheovane/dem/observables.hpp"
#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"
#include "rheovane/dem/system.hpp"

using namespace rheovane::dem;

namespace {

struct Timer {
  std::chrono::steady_clock::time_point w0 = std::chrono::steady_clock::now();
  std::clock_t c0 = std::clock();
  double wall() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count(); }
  double cpu() const { return static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC; }
};

toml::table seed_box(const std::vector<std::string>& sets = {}) {
  toml::table t = toml::parse_file(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/dem-seed-box.toml");
  for (const auto& s : sets) apply_override(t, s);
  return t;
}

double collision_e(double kn, double gamma, double dt) {
  SystemConfig c;
  c.dt = dt;
  c.gravity = {};
  c.min_steps_per_contact = 1.0;
  c.contacts = make_contact_table(kn, kn, kn, 2.0 / 7.0, gamma, 0.5);
  System s(c);
  s.add_grain({0, 0, 0}, {0.5, 0, 0}, 0.5, 1.0);
  s.add_grain({1.05, 0, 0}, {-0.5, 0, 0}, 0.5, 1.0);
  s.finalize();
  s.run(static_cast<std::uint64_t>(0.2 / dt));
  return s.velocities()[1].x - s.velocities()[0].x;
}

void contact_table() {
  const double kn = 2e5, gamma = 50.0;
  const double tc = contact_time(kn, gamma, 0.5), e_exact = restitution_of(kn, gamma, 0.5);
  std::printf("\n### Restitution error and cost against steps per contact (kn = 2e5, gamma_n = 50, e = %.5f)\n\n", e_exact);
  std::printf("| t_c/dt | dt | e measured | e error | seed box wall s per t0 | CPU s per t0 |\n|---|---|---|---|---|---|\n");
  for (double nc : {5.0, 8.0, 9.94, 20.0, 50.0, 100.0}) {
    const double dt = tc / nc;
    const double e = collision_e(kn, gamma, dt);
    toml::table t = seed_box({"dem.min_steps_per_contact=1", "dem.dt=" + std::to_string(dt), "run.settle_time=0.5"});
    DemScene s = build_dem_scene(t, 1);
    settle_and_start_drive(s);  // timed on a settled bed, not on the initial fall
    const double run_t = 0.25;
    Timer tm;
    s.system->run(static_cast<std::uint64_t>(run_t / dt));
    std::printf("| %.3g | %.3g | %.5f | %+.5f | %.3f | %.3f |\n", nc, dt, e, e - e_exact, tm.wall() / run_t, tm.cpu() / run_t);
  }
}

void effects_table() {
  // Every combination starts from the same settled bed (all effects on while settling), so the cost
  // difference is the force loop's, not a different packing's.
  std::printf("\n### Cost of effects on the seed box (1000 grains settled 1 t0 with all effects, then 1000 driven steps)\n\n");
  std::printf("| friction | rotations | ledger | wall s | CPU s | atom-steps/s (CPU) | CPU vs all on |\n|---|---|---|---|---|---|---|\n");
  double all_on = 0.0;
  for (int k = 7; k >= 0; --k) {
    const bool fr = k & 4, ro = k & 2, le = k & 1;
    DemScene s = build_dem_scene(seed_box({"run.settle_time=1.0"}), 1);
    settle_and_start_drive(s);
    s.system->select_effects({fr, ro, le});
    Timer tm;
    s.system->run(1000);
    const double cpu = tm.cpu();
    if (k == 7) all_on = cpu;
    std::printf("| %s | %s | %s | %.3f | %.3f | %.3g | %.0f%% |\n", fr ? "on" : "off", ro ? "on" : "off", le ? "on" : "off",
                tm.wall(), cpu, 1000.0 * static_cast<double>(s.system->atom_count()) / cpu, 100.0 * cpu / all_on);
  }
}

void probe_table() {
  std::printf("\n### Probe velocity: standard error against trajectory length (seed box, A = 0.1, f = 2, F = 500)\n\n");
  DemScene s = build_dem_scene(seed_box(), 1);
  settle_and_start_drive(s);
  System& sys = *s.system;
  const double dt = sys.config().dt, sample = 0.05, total = 20.0;
  std::vector<double> x;
  Timer tm;
  x.push_back(sys.body(s.probe).ref.x);
  for (int k = 0; k < static_cast<int>(total / sample); ++k) {
    sys.run(static_cast<std::uint64_t>(std::llround(sample / dt)));
    x.push_back(sys.body(s.probe).ref.x);
  }
  const double wall_per_t0 = tm.wall() / total, cpu_per_t0 = tm.cpu() / total;
  std::printf("| trajectory t0 | mean v (d/t0) | standard error (8 blocks) | wall s | CPU s |\n|---|---|---|---|---|\n");
  for (double T : {1.25, 2.5, 5.0, 10.0, 20.0}) {
    const auto n = static_cast<std::size_t>(T / sample);
    const double v = (x[n] - x[0]) / T;
    const std::size_t nb = 8, per = n / nb;
    double m = 0, m2 = 0;
    for (std::size_t b = 0; b < nb; ++b) {
      const double vb = (x[(b + 1) * per] - x[b * per]) / (static_cast<double>(per) * sample);
      m += vb;
      m2 += vb * vb;
    }
    m /= nb;
    const double var = (m2 / nb - m * m) * nb / (nb - 1);
    std::printf("| %.3g | %.4f | %.4f | %.2f | %.2f |\n", T, v, std::sqrt(std::max(var, 0.0) / nb), T * wall_per_t0, T * cpu_per_t0);
  }
}

void rig_table() {
  std::printf("\n### Rig scene cost per simulated second against grain count (steel, the scene's dt)\n\n");
  std::printf("| grains | atoms | wall s per simulated s | CPU s per simulated s | set-up + 0.1 s settling, wall s |\n|---|---|---|---|---|\n");
  for (int n : {300, 600, 1200, 2600}) {
    toml::table t = toml::parse_file(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/dem-rig-steel.toml");
    apply_override(t, "rig.grains=" + std::to_string(n));
    apply_override(t, "rig.vane_center_height_m=0.015");
    apply_override(t, "run.settle_time=0.1");
    Timer setup;
    DemScene s = build_dem_scene(t, 1);
    settle_and_start_drive(s);
    const double setup_s = setup.wall();
    const double sim_s = 0.02;
    const auto steps = static_cast<std::uint64_t>(s.units.time_from_si(sim_s) / s.system->config().dt);
    Timer tm;
    s.system->run(steps);
    std::printf("| %d | %zu | %.1f | %.1f | %.2f |\n", n, s.system->atom_count(), tm.wall() / sim_s, tm.cpu() / sim_s, setup_s);
  }
}

// The ledger's cost and each observable's, as shares of the step's own cost, on the driven seed box
// (e = 0.9, f = 2.4/t0, settled 1 t0). Alternating blocks of the same run (ledger on and off; sampled
// and not), so a loaded machine slows both sides alike; process CPU time.
void observables_table() {
  DemScene s = build_dem_scene(seed_box({"contact.e_g=0.9", "contact.e_b=0.9", "drive.frequency=2.4",
                                         "run.settle_time=1.0"}), 1);
  settle_and_start_drive(s);
  System& sys = *s.system;
  const auto block = static_cast<std::uint64_t>(std::llround(0.05 / sys.config().dt));  // one sample interval
  double on = 0.0, off = 0.0;
  constexpr int kBlocks = 200;
  for (int k = 0; k < kBlocks; ++k) {
    sys.select_effects({true, true, k % 2 == 0});
    Timer tm;
    sys.run(block);
    (k % 2 == 0 ? on : off) += tm.cpu();
  }
  sys.select_effects({true, true, true});
  std::printf("\n### Cost of the ledger and of each observable (driven seed box, sampled every 0.05 t0 = %llu steps)\n\n",
              static_cast<unsigned long long>(block));
  std::printf("ledger: %.1f%% of the step without it (%d blocks each, CPU %.3f s on, %.3f s off)\n\n",
              100.0 * (on - off) / off, kBlocks / 2, on, off);
  std::printf("| observable | one sample, us (CPU) | cost vs the steps between samples |\n|---|---|---|\n");
  const std::vector<std::string> all = s.observables;
  double run_cpu = 0.0;
  int run_blocks = 0;
  for (const std::string& name : std::vector<std::string>{"(time, drive only)", "probe", "top_plate", "coordination",
                                                           "energies", "dissipation", "ledger", "overlap", "(all)"}) {
    s.observables = name == "(all)" ? all : name[0] == '(' ? std::vector<std::string>{} : std::vector<std::string>{name};
    Recorder rec(s);
    double sample_cpu = 0.0;
    for (int k = 0; k < 10; ++k) {
      Timer run;
      sys.run(block);
      run_cpu += run.cpu();
      ++run_blocks;
      Timer tm;
      for (int r = 0; r < 10; ++r) rec.sample(s);
      sample_cpu += tm.cpu() / 10.0;
    }
    const double per_sample = sample_cpu / 10.0, per_block = run_cpu / run_blocks;
    std::printf("| %s | %.1f | %.2f%% |\n", name.c_str(), 1e6 * per_sample, 100.0 * per_sample / per_block);
  }
  s.observables = all;
}

void memory_table() {
  std::printf("\n### Memory\n\n| scene | grains | atoms | bytes | bytes per grain |\n|---|---|---|---|---|\n");
  for (int n : {1000, 4000}) {
    toml::table t = seed_box({"box.grains=" + std::to_string(n)});
    DemScene s = build_dem_scene(t, 1);
    s.system->run(200);
    std::printf("| seed box | %d | %zu | %zu | %.0f |\n", n, s.system->atom_count(), s.system->memory_bytes(),
                static_cast<double>(s.system->memory_bytes()) / n);
  }
}

// The seed's numerical experiment in miniature: probe velocity against f/f1 at A = 0.1 d (f1 =
// sqrt(g/A)/2 pi), each point settled 2 t0 and averaged over 10 t0 (the seed: 3e5 t0).
// ratios: f/f1 values; extra: scene overrides (e.g. contact.e_b=0.7).
void seed_sweep_table(const std::vector<double>& ratios, const std::vector<std::string>& extra) {
  std::printf("\n### Seed box: probe velocity against f/f1 (A = 0.1 d, F = 500, 10 t0 per point%s)\n\n",
              extra.empty() ? "" : (", " + extra.front()).c_str());
  std::printf("| f/f1 | f (1/t0) | Gamma | probe v (d/t0) | coordination | E_rot/E_tra | bottom share of dissipation | CPU s |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  const double f1 = std::sqrt(10.0 / 0.1) / (2.0 * 3.141592653589793);
  for (double r : ratios) try {
    const double f = r * f1;
    std::vector<std::string> sets = extra;
    sets.push_back("drive.frequency=" + std::to_string(f));
    DemScene s = build_dem_scene(seed_box(sets), 1);
    settle_and_start_drive(s);
    System& sys = *s.system;
    Timer tm;
    const double x0 = sys.body(s.probe).ref.x, t0 = sys.time();
    const EnergyLedger l0 = sys.ledger();
    double coord = 0.0, erot = 0.0, etra = 0.0;
    for (int k = 0; k < 20; ++k) {
      sys.run(1000);
      const Snapshot snap = sys.snapshot();
      coord += snap.coordination / 20.0;
      erot += snap.e_rot_per_grain / 20.0;
      etra += snap.e_tra_per_grain / 20.0;
    }
    const EnergyLedger l1 = sys.ledger();
    const double db = l1.dissipated_boundary - l0.dissipated_boundary, dg = l1.dissipated_bulk - l0.dissipated_bulk;
    const double v = (sys.body(s.probe).ref.x - x0) / (sys.time() - t0);
    const double gamma = 0.1 * std::pow(2.0 * 3.141592653589793 * f, 2) / 10.0;
    std::printf("| %.1f | %.3f | %.2f | %.4f | %.2f | %.3f | %.2f | %.2f |\n", r, f, gamma, v, coord,
                etra > 0 ? erot / etra : 0.0, db / std::max(db + dg, 1e-300), tm.cpu());
  } catch (const DemRefusal& e) {
    std::printf("| %.1f | %.3f | - | refused: %s | | | | |\n", r, r * f1, e.what());
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "all";
  if (what == "contact" || what == "all") contact_table();
  if (what == "effects" || what == "all") effects_table();
  if (what == "probe" || what == "all") probe_table();
  if (what == "rig" || what == "all") rig_table();
  if (what == "memory" || what == "all") memory_table();
  if (what == "observables" || what == "all") observables_table();
  if (what == "seedsweep" || what == "all") {
    // seedsweep [f/f1,f/f1,...] [key=value ...]
    std::vector<double> ratios{0.5, 1.0, 2.0, 4.0, 8.0};
    if (argc > 2) {
      ratios.clear();
      std::stringstream list(argv[2]);
      for (std::string item; std::getline(list, item, ',');) ratios.push_back(std::stod(item));
    }
    std::vector<std::string> extra;
    for (int a = 3; a < argc; ++a) extra.emplace_back(argv[a]);
    seed_sweep_table(ratios, extra);
  }
  return 0;
}
