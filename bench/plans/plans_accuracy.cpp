// Accuracy against rig time (issue 12 item 3): the error of f1 and f2 against the rig minutes a
// plan takes (settle + dwell per point, not wall time), for uniform grids of several steps and
// for the adaptive plan at several tolerances, every plan on the same seeds, through the real
// sweep engine on the surrogate rig at pace 0. Prints a markdown table: per plan the points,
// rig minutes, and the worst |error| over the seeds against the model's own f1 and f2; then
// which plans reach the goal (f1 +- goal_f1, f2 +- goal_f2 on every seed) and the rig-time
// ratio of the cheapest uniform grid that does to the adaptive plan that does.
//
//   rheovane_plans_accuracy [--material steel] [--amplitude-mm 0.026] [--seeds 3]
//                           [--goal-f1 2] [--goal-f2 5]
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
  int seeds = 3;
  double goal_f1 = 2.0, goal_f2 = 5.0;
};

struct Truth {
  double f1 = 0.0, f2 = 0.0;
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

struct Result {
  double rig_min = 0.0;  // mean over seeds
  double points = 0.0;   // mean over seeds
  double worst_f1 = 0.0, worst_f2 = 0.0;  // max |error| over seeds; inf when not found
  double stated_f1 = 0.0, stated_f2 = 0.0;  // max error the run itself states (f1_err_hz, f2_err_hz)
  int claimed = 0;       // adaptive: seeds where it said every target was within tolerance
};

std::string scene_text(const Options& o, int seed) {
  std::ostringstream os;
  os << "[scene]\nmodel='surrogate'\npace=0.0\nseed=" << seed << "\n[material]\nname='" << o.material << "'\n";
  return os.str();
}

json run_one(const SweepPlan& plan, const std::string& scene, const std::filesystem::path& dir) {
  const auto s = sim::parse_scene(scene, "bench.toml");
  auto rig = sim::make_virtual_rig(s);
  RunStore store(dir);
  SweepEngine engine(*rig, store, "bench", [](const std::string&, const json&) {});
  if (!engine.start(plan, {"bench", "in-process", ""})) throw std::runtime_error("engine busy");
  engine.join();
  return engine.status()["run"];
}

double error_of(const json& tr, const char* key, double truth) {
  const json v = tr.value(key, json());
  return v.is_number() ? std::fabs(v.get<double>() - truth) : INFINITY;
}

Result measure(const Plan& p, const Options& o, const Truth& truth, const std::filesystem::path& dir) {
  Result r;
  for (int seed = 1; seed <= o.seeds; ++seed) {
    const json run = run_one(p.plan, scene_text(o, seed), dir);
    double rig_s = 0.0;
    for (const auto& pt : run["points"]) rig_s += pt.value("settle_taken_s", 0.0) + pt.value("dwell_taken_s", 0.0);
    r.rig_min += rig_s / 60.0 / o.seeds;
    r.points += static_cast<double>(run["points"].size()) / o.seeds;
    r.worst_f1 = std::max(r.worst_f1, error_of(run["transitions"], "f1_hz", truth.f1));
    r.worst_f2 = std::max(r.worst_f2, error_of(run["transitions"], "f2_hz", truth.f2));
    r.stated_f1 = std::max(r.stated_f1, error_of(run["transitions"], "f1_err_hz", 0.0));
    r.stated_f2 = std::max(r.stated_f2, error_of(run["transitions"], "f2_err_hz", 0.0));
    if (p.adaptive && run["adaptive"].value("stopped", "") == "tolerance") ++r.claimed;
    std::filesystem::remove_all(dir);
  }
  return r;
}

std::vector<Plan> plans_for(const Options& o, double lo, double hi) {
  std::vector<Plan> plans;
  for (double step : {40.0, 20.0, 10.0, 5.0, 4.0, 2.5}) {
    Plan p{"uniform " + std::to_string(step).substr(0, 4) + " Hz", {}, false};
    p.plan.material = o.material;
    p.plan.amplitude_m = o.a_mm * 1e-3;
    for (double f = lo; f <= hi + 1e-9; f += step) p.plan.frequencies_hz.push_back(f);
    plans.push_back(p);
  }
  for (double scale : {4.0, 2.0, 1.0, 0.5}) {
    Plan p;
    std::ostringstream name;
    name << "adaptive f1 +-" << o.goal_f1 * scale << ", f2 +-" << o.goal_f2 * scale;
    p.name = name.str();
    p.adaptive = true;
    p.plan.material = o.material;
    p.plan.amplitude_m = o.a_mm * 1e-3;
    for (int i = 0; i < 12; ++i) p.plan.frequencies_hz.push_back(std::round((lo + (hi - lo) * i / 11.0) * 100.0) / 100.0);
    p.plan.adaptive = AdaptiveSpec{{{TransitionTarget::f1, o.goal_f1 * scale}, {TransitionTarget::f2, o.goal_f2 * scale}}, 120, 0.0};
    plans.push_back(p);
  }
  return plans;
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
    else throw std::invalid_argument("unknown option " + k + " (--material, --amplitude-mm, --seeds, --goal-f1, --goal-f2)");
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  const Options o = parse(argc, argv);
  sim::Scene scene = sim::parse_scene(scene_text(o, 1), "bench.toml");
  const sim::SurrogateParams params = sim::surrogate_params_from(scene);
  const Truth truth = truth_of(params, o.a_mm * 1e-3);
  const double f1th = sim::onset_frequency_hz(o.a_mm * 1e-3, params.g);
  const double lo = std::round(0.6 * f1th), hi = std::round(std::min(1000.0, 1.35 * truth.f2));
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-bench-plans-" + std::to_string(::getpid()));
  std::printf("%s, A = %g mm, %g-%g Hz, %d seeds; truth f1 = %.2f Hz, f2 = %.2f Hz; goal f1 +-%g, f2 +-%g Hz\n\n",
              o.material.c_str(), o.a_mm, lo, hi, o.seeds, truth.f1, truth.f2, o.goal_f1, o.goal_f2);
  std::printf("| plan | points | rig min | worst abs(f1 error) Hz | worst abs(f2 error) Hz | reaches goal | worst stated "
              "f1 / f2 error Hz | states goal |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  double cheapest_uniform = INFINITY, cheapest_adaptive = INFINITY;
  double stated_uniform = INFINITY, stated_adaptive = INFINITY;
  for (const Plan& p : plans_for(o, lo, hi)) {
    const Result r = measure(p, o, truth, dir);
    const bool reaches = r.worst_f1 <= o.goal_f1 && r.worst_f2 <= o.goal_f2;
    const bool states = reaches && r.stated_f1 <= o.goal_f1 && r.stated_f2 <= o.goal_f2;
    const std::string claimed =
        p.adaptive ? " (stopped at tolerance on " + std::to_string(r.claimed) + "/" + std::to_string(o.seeds) + ")" : "";
    std::printf("| %s | %.1f | %.2f | %.2f | %.2f | %s | %.2f / %.2f | %s%s |\n", p.name.c_str(), r.points, r.rig_min,
                r.worst_f1, r.worst_f2, reaches ? "yes" : "no", r.stated_f1, r.stated_f2, states ? "yes" : "no",
                claimed.c_str());
    std::fflush(stdout);
    double& cheapest = p.adaptive ? cheapest_adaptive : cheapest_uniform;
    double& stated = p.adaptive ? stated_adaptive : stated_uniform;
    if (reaches) cheapest = std::min(cheapest, r.rig_min);
    if (states) stated = std::min(stated, r.rig_min);
  }
  std::printf("\nreaching the goal (actual error on every seed): cheapest uniform %.2f rig min, cheapest adaptive %.2f, "
              "ratio %.2f\n",
              cheapest_uniform, cheapest_adaptive, cheapest_uniform / cheapest_adaptive);
  std::printf("reaching it and stating it (the run's own error bars within the goal too): uniform %.2f, adaptive %.2f, "
              "ratio %.2f\n",
              stated_uniform, stated_adaptive, stated_uniform / stated_adaptive);
  return 0;
}
