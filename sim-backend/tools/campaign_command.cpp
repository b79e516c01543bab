#include "campaign_command.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <hdf5.h>

#include <chrono>
#include <cstdio>
#include <deque>
#include <iostream>

#include "mpi_ranks.hpp"
#include "rheovane/campaign/point.hpp"
#include "rheovane/campaign/spec.hpp"
#include "rheovane/campaign/store.hpp"

namespace rheovane::campaign::tools {
namespace {

struct Options {
  std::string spec_path, out_dir;
  bool dry_run = false, quiet = false;
};

// Exit codes: 0 done, 2 a bad spec or folder, 3 a point the DEM refused (the others are done).
constexpr int kBadSpec = 2, kRefused = 3;

std::string describe(const PointResult& r) {
  if (r.stop == StopReason::refused) return "refused: " + r.detail;
  const std::string unit = r.observable == "omega" ? "rad/s" : "d/t0";
  return fmt::format("{} = {:.4g} +- {:.2g} {}{} (transient {:.3g} {}{}, averaged {:.3g} {}, stop: {}, {:.1f} s wall)",
                     r.observable, r.value, r.stderr_, unit, r.stderr_converged ? "" : " (error not converged)", r.transient,
                     r.time_unit, r.transient_found ? "" : " not found: half the run cut", r.t_averaged, r.time_unit,
                     to_string(r.stop), r.wall_s);
}

// Rank 0: every point's scene must build before anything runs; returns what is left to run.
std::deque<std::size_t> plan(const CampaignSpec& spec, const std::vector<Point>& points, const CampaignStore& store,
                             const Options& o) {
  for (const Point& p : points) check_point(spec, p);
  std::deque<std::size_t> todo;
  for (const Point& p : points) {
    if (!store.load(p)) todo.push_back(p.index);
  }
  std::printf("campaign %s: %zu points, %zu done before, %zu to run; results in %s\n", spec.spec_path.string().c_str(),
              points.size(), points.size() - todo.size(), todo.size(), store.dir().string().c_str());
  if (o.dry_run) {
    for (const Point& p : points) std::printf("  %4zu %s %s%s\n", p.index, p.id.c_str(), p.label().c_str(), store.load(p) ? " (done)" : "");
  }
  std::fflush(stdout);
  return todo;
}

int run_points(const CampaignSpec& spec, const std::vector<Point>& points, const CampaignStore& store, WorkSource& work,
               const Ranks& ranks, const Options& o) {
  int refused = 0;
  while (const std::optional<std::size_t> n = work.next()) {
    const Point& p = points[*n];
    const PointRun run = run_point(spec, p, [&] { work.serve(); });
    store.save(spec, p, run);
    if (run.result.stop == StopReason::refused) ++refused;
    if (!o.quiet) {
      std::printf("[rank %d] point %zu/%zu %s: %s\n", ranks.rank, p.index + 1, points.size(), p.label().c_str(),
                  describe(run.result).c_str());
      std::fflush(stdout);
    }
  }
  work.finish();
  return refused;
}

int run(const Options& o, const Ranks& ranks) {
  const auto wall0 = std::chrono::steady_clock::now();
  CampaignSpec spec;
  std::vector<Point> points;
  CampaignStore store(o.out_dir);
  std::deque<std::size_t> todo;
  int status = 0;
  try {
    spec = load_spec(o.spec_path);
    points = expand(spec);
    if (ranks.rank == 0) {
      store.prepare();
      todo = plan(spec, points, store, o);
    }
  } catch (const std::exception& e) {
    if (ranks.rank == 0) std::cerr << "rheovane-sim campaign: " << e.what() << "\n";
    status = kBadSpec;
  }
  status = broadcast_status(ranks, status);
  if (status != 0 || o.dry_run) return status;
  std::unique_ptr<WorkSource> work = make_work_source(ranks, std::move(todo));
  const int refused = run_points(spec, points, store, *work, ranks, o);
  wait_for_all(ranks);
  if (ranks.rank != 0) return refused ? kRefused : 0;
  store.write_points_csv(spec, points);
  store.write_campaign_h5(spec, points);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::printf("campaign done: %zu points on %d rank%s in %.1f s wall; wrote %s and %s\n", points.size(), ranks.size,
              ranks.size == 1 ? "" : "s", wall, (store.dir() / "points.csv").string().c_str(),
              (store.dir() / "campaign.h5").string().c_str());
  return refused ? kRefused : 0;
}

}  // namespace

int campaign_main(int argc, char** argv) {
  CLI::App app{"Run a grid of DEM points from a campaign spec (alone, or under mpirun -np N over N ranks)"};
  Options o;
  app.add_option("spec", o.spec_path, "campaign spec (TOML), e.g. scenes/campaigns/seed-fig4.toml")->required();
  app.add_option("--out", o.out_dir, "output folder: points/, points.csv, campaign.h5 (rerun to finish a killed campaign)")
      ->required();
  app.add_flag("--dry-run", o.dry_run, "check the spec and every point's scene, list the points, run nothing");
  app.add_flag("--quiet", o.quiet, "no line per point");
  CLI11_PARSE(app, argc, argv);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // its failures reach the user as exceptions naming the file
  Ranks ranks;
  try {
    ranks = start_ranks(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "rheovane-sim campaign: " << e.what() << "\n";
    return kBadSpec;
  }
  int code = 0;
  try {
    code = run(o, ranks);
  } catch (const std::exception& e) {
    std::cerr << "rheovane-sim campaign: rank " << ranks.rank << ": " << e.what() << "\n";
    abort_ranks(ranks, kBadSpec);
    code = kBadSpec;
  }
  stop_ranks(ranks);
  return code;
}

}  // namespace rheovane::campaign::tools
