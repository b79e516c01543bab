// rheovane-sim: runs one DEM scene standalone. Shows progress on stderr, writes the observables to
// HDF5 (--out), and prints its throughput in atom-steps/s as the last line of stdout.
// `rheovane-sim campaign SPEC --out DIR` runs a grid of points instead (campaign_command.hpp).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "campaign_command.hpp"
#include "lammps_data.hpp"
#include "rheovane/campaign/series_h5.hpp"
#include "rheovane/dem/observables.hpp"
#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

using namespace rheovane::dem;

// "settled for t = 2" (the [run] settle_time the clock has already run through).
std::string fmt_settled(double t) {
  char b[64];
  std::snprintf(b, sizeof b, "settled for t = %.6g", t);
  return b;
}

int main(int argc, char** argv) {
  if (argc > 1 && std::string_view(argv[1]) == "campaign") return rheovane::campaign::tools::campaign_main(argc - 1, argv + 1);
  CLI::App app{"Run a DEM scene of rheovane (reduced units d, m, t0; rig scenes take SI inputs)"};
  app.set_version_flag("--version", "rheovane-sim " RHEOVANE_VERSION);
  app.footer("A grid of points (over MPI ranks under mpirun): rheovane-sim campaign SPEC.toml --out DIR; "
             "see rheovane-sim campaign --help and docs/CAMPAIGNS.md.");
  std::string scene_path, out_path, lammps_path;
  std::uint64_t steps = 0;
  double time = -1.0;
  std::vector<std::string> sets;
  int threads = 0;
  bool quiet = false, no_settle = false;
  app.add_option("scene", scene_path, "scene file (TOML), e.g. scenes/dem-seed-box.toml")->required();
  auto* steps_opt = app.add_option("--steps", steps, "steps to run after settling");
  app.add_option("--time", time, "simulated time to run after settling (t0; seconds for rig scenes)")->excludes(steps_opt);
  app.add_option("--set", sets, "override a scene value, e.g. --set contact.e_g=0.8 --set drive.frequency=2");
  app.add_option("--threads", threads, "OpenMP threads (default: [dem] threads)");
  app.add_option("--out", out_path, "write the observables to this HDF5 file");
  app.add_option("--write-lammps-data", lammps_path, "write the initial state as a LAMMPS data file (seed box)");
  app.add_flag("--quiet", quiet, "no progress lines");
  app.add_flag("--no-settle", no_settle, "skip [run] settle_time");
  CLI11_PARSE(app, argc, argv);

  try {
    toml::table table;
    try {
      table = toml::parse_file(scene_path);
    } catch (const toml::parse_error& e) {
      std::cerr << scene_path << ":" << e.source().begin.line << ": not a valid TOML scene: " << e.description() << "\n";
      return 2;
    }
    for (const std::string& s : sets) apply_override(table, s);
    SceneKeyRecorder keys;
    const auto seed = static_cast<std::uint64_t>(scene_value(table, "scene.seed", 1, 0, 9e15));
    DemScene scene = build_dem_scene(table, seed, threads);
    keys.accept("rig.torque_at_3v_nm");  // the daemon's motor drives the vane; rheovane-sim does not
    keys.refuse_unread(table, kDemSceneTables);
    if (!lammps_path.empty()) tools::write_lammps_data(lammps_path, scene);
    for (const std::string& n : scene.notes) std::cerr << "rheovane-sim: " << n << "\n";
    if (no_settle) scene.settle_time = 0.0;
    settle_and_start_drive(scene);
    System& sys = *scene.system;
    const double dt = sys.config().dt;
    const double scale = scene.geometry == "rig" ? scene.units.t0_s : 1.0;  // rig: seconds on the command line
    std::uint64_t total = steps;
    if (time >= 0.0) total = static_cast<std::uint64_t>(std::llround(time / scale / dt));
    if (steps_opt->count() == 0 && time < 0.0) total = static_cast<std::uint64_t>(std::llround(scene.run_time / dt));
    const auto sample_steps = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(scene.sample_every / dt)));

    Recorder rec(scene);
    rec.sample(scene);
    const double t_start = sys.time();  // the clock after settling: the run's own time starts here
    if (!quiet) {
      std::fprintf(stderr, "rheovane-sim: %s; running %llu steps (dt = %.3g, t = %.6g to %.6g)\n",
                   t_start > 0.0 ? fmt_settled(t_start).c_str() : "no settling", static_cast<unsigned long long>(total), dt,
                   t_start, t_start + static_cast<double>(total) * dt);
    }
    const auto wall0 = std::chrono::steady_clock::now();
    auto last_report = wall0;
    std::uint64_t done = 0;
    int exit_code = 0;
    try {
      while (done < total) {
        const std::uint64_t chunk = std::min(sample_steps, total - done);
        sys.run(chunk);
        done += chunk;
        rec.sample(scene);
        const auto now = std::chrono::steady_clock::now();
        if (!quiet && std::chrono::duration<double>(now - last_report).count() > 1.0) {
          last_report = now;
          const double w = std::chrono::duration<double>(now - wall0).count();
          std::fprintf(stderr, "rheovane-sim: step %llu / %llu (%.0f%%), t = %.4g, %.3g atom-steps/s\n",
                       static_cast<unsigned long long>(done), static_cast<unsigned long long>(total),
                       100.0 * static_cast<double>(done) / static_cast<double>(total), sys.time(),
                       static_cast<double>(done) * static_cast<double>(sys.atom_count()) / w);
        }
      }
    } catch (const DemRefusal& e) {
      std::cerr << "rheovane-sim: run stopped: " << e.what() << "\n";
      exit_code = 3;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (!quiet && last_report == wall0) {  // a run shorter than the report interval still says where it got
      std::fprintf(stderr, "rheovane-sim: step %llu / %llu (%.0f%%), t = %.4g, in %.3g s\n", static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(total), total ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0,
                   sys.time(), wall);
    }
    for (const std::string& w : sys.warnings()) std::cerr << "rheovane-sim: warning: " << w << "\n";
    const EnergyLedger l = sys.ledger();
    std::printf("scene %s: %zu grains, %zu atoms, %llu steps after settling (t = %.6g of run, clock %.6g with the settling), "
                "%llu neighbour builds, %.3g MB, %.3g s wall\n",
                scene.name.c_str(), sys.grain_count(), sys.atom_count(), static_cast<unsigned long long>(done),
                sys.time() - t_start, sys.time(), static_cast<unsigned long long>(sys.rebuilds()),
                static_cast<double>(sys.memory_bytes()) / 1e6, wall);
    if (sys.config().effects.ledger) {
      std::printf("ledger: injected %.6g, dissipated bottom %.6g, bulk %.6g, energy change %.6g, residual %.3g\n",
                  l.injected, l.dissipated_boundary, l.dissipated_bulk, l.energy - l.energy_start, l.residual());
    }
    if (scene.probe >= 0 && rec.rows() > 1) {
      const Column* x = rec.find("probe_x");
      const Column* t = rec.find("time");
      if (x && t) std::printf("probe mean velocity %.6g d/t0\n", (x->values.back() - x->values.front()) / (t->values.back() - t->values.front()));
    }
    if (!out_path.empty()) {
      std::ifstream in(scene_path);
      std::stringstream text;
      text << in.rdbuf();
      std::vector<std::string> notes = scene.notes;
      for (const std::string& s : sets) notes.push_back("--set " + s);
      rheovane::campaign::write_series_h5(out_path, rec, notes, text.str());
      std::printf("wrote %s (%zu samples)\n", out_path.c_str(), rec.rows());
    }
    const double rate = wall > 0.0 ? static_cast<double>(done) * static_cast<double>(sys.atom_count()) / wall : 0.0;
    std::printf("throughput: %.4g atom-steps/s (%zu atoms x %llu steps in %.3f s, %d threads)\n", rate,
                sys.atom_count(), static_cast<unsigned long long>(done), wall, sys.config().threads);
    return exit_code;
  } catch (const DemRefusal& e) {
    std::cerr << "rheovane-sim: refused: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "rheovane-sim: " << e.what() << "\n";
    return 2;
  }
}
