// settle_table: what the settling rule and the early end of the dwell cost and buy, on the
// surrogate rig (whose steady omega is known exactly). For each rule, sweeps of 40..400 Hz at
// A = 0.026 mm (dwell 2 s) over several seeds; reports the time per point, the error of omega
// against the model's steady omega (RMS, relative to omega_max, and the mean signed error in
// standard errors: a transient left in the window shows as a bias), and f1's error against
// sqrt(g/A)/2pi. Usage: settle_table [--seeds 3]
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <numbers>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/surrogate_model.hpp"

using namespace rheovane;

namespace {

struct Rule {
  const char* name;
  bool stationary;
  double settle_s;  // the plan's settle time: the fixed wait, or the stationarity test's maximum
  double target_stderr;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"settle_table: settling rule and early end, accuracy against time"};
  int seeds = 3;
  app.add_option("--seeds", seeds, "scene seeds per rule")->check(CLI::Range(1, 20));
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);
  const double a_m = 0.026e-3;
  const double f1_theory = std::sqrt(9.81 / a_m) / (2 * std::numbers::pi);
  const std::vector<Rule> rules{{"fixed 0.3 s", false, 0.3, 0.0},          {"fixed 0.6 s", false, 0.6, 0.0},
                                {"fixed 1.0 s (skeleton)", false, 1.0, 0.0}, {"fixed 2.0 s", false, 2.0, 0.0},
                                {"stationary test, max 2 s", true, 2.0, 0.0}, {"stationary, max 2 s + early end SE<0.004", true, 2.0, 0.004}};
  std::printf("| rule | sim time per point (s) | settle (s) | dwell (s) | RMS error / omega_max | mean error / SE | |f1 - theory| / theory |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
  const auto dir = std::filesystem::temp_directory_path() / ("rheovane-settle-table-" + std::to_string(::getpid()));
  for (const Rule& r : rules) {
    double sq = 0, zsum = 0, settle = 0, dwell = 0, f1err = 0, simtime = 0;
    double n = 0, npoints = 0, nframes = 0;
    for (int seed = 1; seed <= seeds; ++seed) {
      const sim::Scene scene = sim::parse_scene("[scene]\nmodel='surrogate'\nseed=" + std::to_string(seed) + "\n", "t.toml");
      const sim::SurrogateParams params = sim::surrogate_params_from(scene);
      auto rig = sim::make_virtual_rig(scene);
      daemon::RunStore store(dir);
      daemon::acq::LoopOptions o;
      o.settle.stationary_test = r.stationary;
      o.settle.target_stderr_rad_s = r.target_stderr;
      std::mutex m;
      std::vector<daemon::json> frames;
      daemon::SweepEngine engine(*rig, store, "table", [](const std::string&, const daemon::json&) {}, o);
      engine.acquisition().set_publisher([&](daemon::acq::LiveFrame&& f) {
        if (f.method != "live.point") return;
        std::lock_guard lock(m);
        frames.push_back(f.params["point"]);
      });
      daemon::SweepPlan plan;
      plan.amplitude_m = a_m;
      for (double f = 40; f <= 400; f += 20) plan.frequencies_hz.push_back(f);
      plan.dwell_s = 2.0;
      plan.settle_s = r.settle_s;
      const double t_start = rig->clock().now_s();
      engine.start(plan, {"table", "in-process"});
      engine.join();
      simtime += rig->clock().now_s() - t_start;
      npoints += static_cast<double>(plan.frequencies_hz.size());
      const daemon::json st = engine.status();
      const double omega_max = params.b_rad_s_per_mm * a_m * 1e3;
      for (const auto& p : st["run"]["points"]) {
        if (!p["omega_rad_s"].is_number()) continue;
        const double truth = sim::steady_omega(params, p["frequency_hz"].get<double>(), a_m, plan.motor_voltage_v);
        const double w = p["omega_rad_s"].get<double>(), se = p["omega_err_rad_s"].get<double>();
        sq += std::pow((w - truth) / omega_max, 2);
        if (se > 0 && truth > 0) zsum += (w - truth) / se;
        ++n;
      }
      std::lock_guard lock(m);
      nframes += static_cast<double>(frames.size());  // the last frame may still be in flight: average over those seen
      for (const auto& f : frames) {
        settle += f["acquisition"]["settle_s"].get<double>();
        dwell += f["acquisition"]["dwell_s"].get<double>();
      }
      const auto& f1 = st["run"]["transitions"]["f1_hz"];
      f1err += f1.is_number() ? std::abs(f1.get<double>() - f1_theory) / f1_theory : 1.0;
      engine.acquisition().set_publisher({});
    }
    std::printf("| %s | %.2f | %.2f | %.2f | %.4f | %+.2f | %.3f |\n", r.name, simtime / npoints, settle / nframes,
                dwell / nframes, std::sqrt(sq / n), zsum / n, f1err / seeds);
    std::fflush(stdout);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
