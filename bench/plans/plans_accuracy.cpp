// Accuracy against rig time (issue 12 item 3): the error of f1 and f2 against the rig minutes a
// plan takes (settle + dwell per point, not wall time), for uniform grids of several steps and
// for the adaptive plan at several tolerances, every plan on the same seeds, through the real
// sweep engine on an emulated rig at pace 0. Prints a markdown table: per plan the points, rig
// minutes, the RMS and worst error over the seeds against the truth, and the errors the runs
// state; then the rig-time ratio of the cheapest uniform grid to the cheapest adaptive plan that
// reach the goal, in two readings (docs/performance/plans.md):
//   - states the goal: every seed's own error bars are within the goal and the RMS of the actual
//     errors is within it too (what a technician can rely on without knowing the truth);
//   - actual error only: the RMS of the actual errors is within the goal.
// The truth: on the surrogate, the crossings of its noise-free curve; on a scene file (the DEM
// rig), the mean over the seeds of the reference grid (--reference-step, with its standard error).
//
//   rheovane_plans_accuracy [--material steel] [--amplitude-mm 0.026] [--seeds 12]
//                           [--goal-f1 2] [--goal-f2 5] [--verbose 1]
//                           [--steps 40,10,4x2] [--scales 4,2,1,0.5]
//                           [--scene FILE --freq LO:HI --reference-step 5] [--max-points 120]
//                           [--targets f1]   (f1 alone, where the rig's curve has no f2)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <spdlog/spdlog.h>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/surrogate_model.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

struct Options {
  std::string material = "steel";
  double a_mm = 0.026;
  int seeds = 12;
  double goal_f1 = 2.0, goal_f2 = 5.0;
  bool verbose = false;  // every seed's f1, f2, omega_max and points on stderr
  std::string scene;     // a scene file instead of the built-in surrogate
  double lo = 0.0, hi = 0.0;  // the range; 0: 0.6 f1 to 1.35 f2 of the surrogate
  // Uniform grids: step Hz, and passes over the grid (a grid's f2 error is the noise of the two
  // points around it and of omega_max, which a finer step does not average; repeats do).
  struct Grid {
    double step = 10.0;
    int passes = 1;
  };
  std::vector<Grid> grids{{40, 1}, {30, 1}, {20, 1}, {15, 1}, {12.5, 1}, {10, 1}, {8, 1}, {5, 1}, {4, 1}, {2.5, 1}, {10, 2}, {3.5, 2}, {3.5, 3}};
  std::vector<double> scales{4.0, 2.0, 1.0, 0.5};  // adaptive tolerances, in units of the goal
  double reference_step = 0.0;                      // scene file: the grid whose mean is the truth
  int max_points = 120;                             // the adaptive plan's point budget
  bool f2 = true;                                   // false (--targets f1): f1 alone is planned and judged
};

struct Truth {
  double f1 = 0.0, f2 = 0.0;
  double f1_se = 0.0, f2_se = 0.0;  // of a reference grid's mean; 0 for the noise-free curve
};

// The crossings of 0.1 and 0.5 omega_max of the noise-free curve, on a 0.01 Hz scan.
Truth truth_of(const sim::SurrogateParams& p, double a_m) {
  const double f1th = sim::onset_frequency_hz(a_m, p.g);
  std::vector<double> f, w;
  for (double x = 0.5 * f1th; x < 10.0 * f1th; x += 0.01) {
    f.push_back(x);
    w.push_back(sim::steady_omega(p, x, a_m, 3.0));
  }
  const std::size_t imax = static_cast<std::size_t>(std::max_element(w.begin(), w.end()) - w.begin());
  Truth t;
  for (std::size_t i = 1; i <= imax; ++i)
    if (w[i - 1] < 0.1 * w[imax] && w[i] >= 0.1 * w[imax]) t.f1 = f[i];
  for (std::size_t i = imax + 1; i < f.size(); ++i)
    if (w[i] < 0.5 * w[imax]) {
      t.f2 = f[i];
      break;
    }
  return t;
}

struct Plan {
  std::string name;
  SweepPlan plan;
  bool adaptive = false;
};

// One run's transitions; NAN where a transition was not found.
struct Found {
  double f1 = NAN, f2 = NAN, f1_err = NAN, f2_err = NAN;
};

struct Result {
  double rig_min = 0.0;  // mean over seeds
  double points = 0.0;   // mean over seeds
  std::vector<Found> runs;
  int claimed = 0;  // adaptive: seeds where it said every target was within tolerance
};

sim::Scene scene_for(const Options& o, int seed) {
  if (!o.scene.empty()) {
    sim::Scene s = sim::load_scene(o.scene);
    s.seed = static_cast<std::uint64_t>(seed);
    s.pace = 0.0;
    return s;
  }
  std::ostringstream os;
  os << "[scene]\nmodel='surrogate'\npace=0.0\nseed=" << seed << "\n[material]\nname='" << o.material << "'\n";
  return sim::parse_scene(os.str(), "bench.toml");
}

json run_one(const SweepPlan& plan, const sim::Scene& scene, const std::filesystem::path& dir) {
  auto rig = sim::make_virtual_rig(scene);
  RunStore store(dir);
  SweepEngine engine(*rig, store, "bench", [](const std::string&, const json&) {});
  if (!engine.start(plan, {"bench", "in-process", ""})) throw std::runtime_error("engine busy");
  engine.join();
  return engine.status()["run"];
}

double number_or_nan(const json& tr, const char* key) {
  const json v = tr.value(key, json());
  return v.is_number() ? v.get<double>() : NAN;
}

void print_run(const Plan& p, int seed, const json& run) {
  const json& tr = run["transitions"];
  std::fprintf(stderr, "%s seed %d: %zu points, f1 %s +- %s, f2 %s +- %s, omega_max %s +- %s at %s Hz\n", p.name.c_str(),
               seed, run["points"].size(), tr.value("f1_hz", json()).dump().c_str(),
               tr.value("f1_err_hz", json()).dump().c_str(), tr.value("f2_hz", json()).dump().c_str(),
               tr.value("f2_err_hz", json()).dump().c_str(), tr.value("omega_max_rad_s", json()).dump().c_str(),
               tr.value("omega_max_err_rad_s", json()).dump().c_str(), tr.value("f_max_hz", json()).dump().c_str());
  for (const auto& pt : run["points"])
    std::fprintf(stderr, "    %8.2f Hz omega %.4f +- %.4f  %s\n", pt.value("frequency_hz", 0.0),
                 pt.value("omega_rad_s", json(0.0)).is_number() ? pt["omega_rad_s"].get<double>() : NAN,
                 pt.value("omega_err_rad_s", json(0.0)).is_number() ? pt["omega_err_rad_s"].get<double>() : NAN,
                 pt.value("reason", std::string()).c_str());
}

Result measure(const Plan& p, const Options& o, const std::filesystem::path& dir) {
  Result r;
  for (int seed = 1; seed <= o.seeds; ++seed) {
    const json run = run_one(p.plan, scene_for(o, seed), dir);
    double rig_s = 0.0;
    for (const auto& pt : run["points"]) rig_s += pt.value("settle_taken_s", 0.0) + pt.value("dwell_taken_s", 0.0);
    r.rig_min += rig_s / 60.0 / o.seeds;
    r.points += static_cast<double>(run["points"].size()) / o.seeds;
    const json& tr = run["transitions"];
    r.runs.push_back({number_or_nan(tr, "f1_hz"), number_or_nan(tr, "f2_hz"), number_or_nan(tr, "f1_err_hz"),
                      number_or_nan(tr, "f2_err_hz")});
    if (p.adaptive && run["adaptive"].value("stopped", "") == "tolerance") ++r.claimed;
    if (o.verbose) print_run(p, seed, run);
    std::filesystem::remove_all(dir);
  }
  return r;
}

// Over the seeds: RMS and worst |value - truth|, and the worst stated error (inf where missing).
struct Errors {
  double rms_f1 = 0.0, rms_f2 = 0.0, worst_f1 = 0.0, worst_f2 = 0.0, stated_f1 = 0.0, stated_f2 = 0.0;
};

Errors errors_of(const Result& r, const Truth& t) {
  Errors e;
  auto worse = [](double& acc, double v) { acc = std::isfinite(v) ? std::max(acc, v) : INFINITY; };
  for (const Found& f : r.runs) {
    const double d1 = std::fabs(f.f1 - t.f1), d2 = std::fabs(f.f2 - t.f2);
    e.rms_f1 += d1 * d1 / static_cast<double>(r.runs.size());
    e.rms_f2 += d2 * d2 / static_cast<double>(r.runs.size());
    worse(e.worst_f1, d1);
    worse(e.worst_f2, d2);
    worse(e.stated_f1, f.f1_err);
    worse(e.stated_f2, f.f2_err);
  }
  e.rms_f1 = std::sqrt(e.rms_f1);
  e.rms_f2 = std::sqrt(e.rms_f2);
  if (!std::isfinite(e.rms_f1)) e.rms_f1 = INFINITY;
  if (!std::isfinite(e.rms_f2)) e.rms_f2 = INFINITY;
  return e;
}

SweepPlan base_plan(const Options& o) {
  SweepPlan p;
  p.material = o.material;
  p.amplitude_m = o.a_mm * 1e-3;
  return p;
}

Plan uniform_plan(const Options& o, Options::Grid g) {
  std::ostringstream name;
  name << "uniform " << g.step << " Hz";
  if (g.passes > 1) name << " x " << g.passes;
  Plan p{name.str(), base_plan(o), false};
  for (double f = o.lo; f <= o.hi + 1e-9; f += g.step) p.plan.frequencies_hz.push_back(f);
  p.plan.repeats = g.passes;
  return p;
}

Plan adaptive_plan(const Options& o, double scale) {
  std::ostringstream name;
  name << "adaptive f1 +-" << o.goal_f1 * scale << ", f2 +-" << o.goal_f2 * scale;
  Plan p{name.str(), base_plan(o), true};
  // The coarse pass rheovane gives a range without a step (daemon/src/api.cpp).
  constexpr int coarse = 8;
  for (int i = 0; i < coarse; ++i)
    p.plan.frequencies_hz.push_back(std::round((o.lo + (o.hi - o.lo) * i / (coarse - 1.0)) * 100.0) / 100.0);
  std::vector<AdaptiveTargetSpec> targets{{TransitionTarget::f1, o.goal_f1 * scale}};
  if (o.f2) targets.push_back({TransitionTarget::f2, o.goal_f2 * scale});
  p.plan.adaptive = AdaptiveSpec{targets, o.max_points, 0.0};
  return p;
}

// "10,4x2": a 10 Hz grid, then a 4 Hz grid measured twice.
std::vector<Options::Grid> parse_grids(const std::string& v) {
  std::vector<Options::Grid> out;
  std::stringstream ss(v);
  for (std::string item; std::getline(ss, item, ',');) {
    const auto x = item.find('x');
    out.push_back({std::stod(item.substr(0, x)), x == std::string::npos ? 1 : std::stoi(item.substr(x + 1))});
  }
  return out;
}

std::vector<double> parse_list(const std::string& v) {
  std::vector<double> out;
  std::stringstream ss(v);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(std::stod(item));
  return out;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--material") o.material = v;
    else if (k == "--amplitude-mm") o.a_mm = std::stod(v);
    else if (k == "--seeds") o.seeds = std::stoi(v);
    else if (k == "--goal-f1") o.goal_f1 = std::stod(v);
    else if (k == "--goal-f2") o.goal_f2 = std::stod(v);
    else if (k == "--verbose") o.verbose = v == "1" || v == "yes";
    else if (k == "--scene") o.scene = v;
    else if (k == "--freq") {
      const auto colon = v.find(':');
      o.lo = std::stod(v.substr(0, colon));
      o.hi = std::stod(v.substr(colon + 1));
    } else if (k == "--steps") o.grids = parse_grids(v);
    else if (k == "--scales") o.scales = parse_list(v);
    else if (k == "--reference-step") o.reference_step = std::stod(v);
    else if (k == "--max-points") o.max_points = std::stoi(v);
    else if (k == "--targets") o.f2 = v != "f1";
    else
      throw std::invalid_argument("unknown option " + k +
                                  " (--material, --amplitude-mm, --seeds, --goal-f1, --goal-f2, --verbose 1, --scene, "
                                  "--freq LO:HI, --steps 10,4x2, --scales A,B, --reference-step S, --max-points N, --targets f1)");
  }
  if (!o.scene.empty() && (!(o.hi > o.lo) || !(o.reference_step > 0.0)))
    throw std::invalid_argument("--scene needs --freq LO:HI and --reference-step (the grid whose mean is the truth)");
  return o;
}

// The truth on a scene file: the reference grid's mean over the seeds, and its standard error.
Truth reference_truth(const Result& r, bool f2) {
  Truth t;
  auto mean_se = [&](auto get, double& mean, double& se) {
    std::vector<double> v;
    for (const Found& f : r.runs)
      if (std::isfinite(get(f))) v.push_back(get(f));
    if (v.empty()) throw std::runtime_error("the reference grid found no transition on any seed");
    double s = 0.0, ss = 0.0;
    for (double x : v) s += x;
    mean = s / static_cast<double>(v.size());
    for (double x : v) ss += (x - mean) * (x - mean);
    se = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size())) : INFINITY;
  };
  mean_se([](const Found& f) { return f.f1; }, t.f1, t.f1_se);
  if (f2) mean_se([](const Found& f) { return f.f2; }, t.f2, t.f2_se);
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  Options o = parse(argc, argv);
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-bench-plans-" + std::to_string(::getpid()));
  Truth truth;
  std::vector<Plan> plans;
  std::vector<Result> results;
  if (o.scene.empty()) {
    const sim::SurrogateParams params = sim::surrogate_params_from(scene_for(o, 1));
    truth = truth_of(params, o.a_mm * 1e-3);
    if (!(o.hi > o.lo)) {
      o.lo = std::round(0.6 * sim::onset_frequency_hz(o.a_mm * 1e-3, params.g));
      o.hi = std::round(std::min(1000.0, 1.35 * truth.f2));
    }
  } else {
    const Plan ref = uniform_plan(o, {o.reference_step, 1});
    results.push_back(measure(ref, o, dir));
    plans.push_back(ref);
    truth = reference_truth(results.back(), o.f2);
  }
  for (const Options::Grid& g : o.grids) plans.push_back(uniform_plan(o, g));
  for (double scale : o.scales) plans.push_back(adaptive_plan(o, scale));
  std::printf("%s, A = %g mm, %g-%g Hz, %d seeds; truth f1 = %.2f +- %.2f Hz, f2 = %.2f +- %.2f Hz%s; goal f1 +-%g, "
              "f2 +-%g Hz\n\n",
              o.scene.empty() ? o.material.c_str() : o.scene.c_str(), o.a_mm, o.lo, o.hi, o.seeds, truth.f1, truth.f1_se,
              truth.f2, truth.f2_se, o.scene.empty() ? " (noise-free curve)" : " (the reference grid's mean)", o.goal_f1,
              o.goal_f2);
  std::printf("| plan | points | rig min | RMS f1 / f2 error Hz | worst f1 / f2 error Hz | worst stated f1 / f2 error Hz | "
              "reaches goal (RMS) | states goal |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  double cheapest[2][2] = {{INFINITY, INFINITY}, {INFINITY, INFINITY}};  // [adaptive][states]
  for (std::size_t i = 0; i < plans.size(); ++i) {
    const Plan& p = plans[i];
    if (i >= results.size()) results.push_back(measure(p, o, dir));
    const Result& r = results[i];
    Errors e = errors_of(r, truth);
    if (!o.f2) e.rms_f2 = e.worst_f2 = e.stated_f2 = 0.0;  // not judged
    const bool reaches = e.rms_f1 <= o.goal_f1 && e.rms_f2 <= o.goal_f2;
    const bool states = reaches && e.stated_f1 <= o.goal_f1 && e.stated_f2 <= o.goal_f2;
    const std::string claimed =
        p.adaptive ? " (stopped at tolerance on " + std::to_string(r.claimed) + "/" + std::to_string(o.seeds) + ")" : "";
    std::printf("| %s%s | %.1f | %.2f | %.2f / %.2f | %.2f / %.2f | %.2f / %.2f | %s | %s%s |\n", p.name.c_str(),
                i == 0 && !o.scene.empty() ? " (reference)" : "", r.points, r.rig_min, e.rms_f1, e.rms_f2, e.worst_f1,
                e.worst_f2, e.stated_f1, e.stated_f2, reaches ? "yes" : "no", states ? "yes" : "no", claimed.c_str());
    std::fflush(stdout);
    if (reaches) cheapest[p.adaptive][0] = std::min(cheapest[p.adaptive][0], r.rig_min);
    if (states) cheapest[p.adaptive][1] = std::min(cheapest[p.adaptive][1], r.rig_min);
  }
  std::printf("\nstating the goal (every seed's error bars within it, RMS actual error within it): cheapest uniform "
              "%.2f rig min, cheapest adaptive %.2f, ratio %.2f\n",
              cheapest[0][1], cheapest[1][1], cheapest[0][1] / cheapest[1][1]);
  std::printf("actual error only (RMS within the goal): cheapest uniform %.2f rig min, cheapest adaptive %.2f, ratio "
              "%.2f\n",
              cheapest[0][0], cheapest[1][0], cheapest[0][0] / cheapest[1][0]);
  return 0;
}
