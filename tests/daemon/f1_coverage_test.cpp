// Does the reported f1 error cover the true f1? Over many surrogate runs (each its own noise seed
// and its own frequency grid offset, so the true onset falls anywhere inside a bracket), the
// fraction of runs whose f1 +- f1_err contains sqrt(g/A)/2pi is compared with what the error
// claims. The error is half the bracket spacing combined with the bootstrap spread: a bound at
// least as wide as one standard deviation, so at least 68 % of runs must be covered (allowing
// three binomial standard deviations for the finite count); and it must not buy its coverage by
// being wide: its mean stays under the grid spacing.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

std::string steel_scene_with_seed(int seed) {
  std::ifstream in(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-steel.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const auto at = s.find("seed = 42");
  if (at == std::string::npos) throw std::runtime_error("scenes/surrogate-steel.toml has no 'seed = 42' line");
  return s.replace(at, 9, "seed = " + std::to_string(seed));
}

struct Estimate {
  double f1 = 0, err = 0;
};

std::optional<Estimate> f1_of_run(int seed, double grid_offset_hz) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("rheovane-f1cov-" + std::to_string(::getpid()) + "-" + std::to_string(seed));
  std::filesystem::remove_all(dir);
  const auto rig = sim::make_virtual_rig(sim::parse_scene(steel_scene_with_seed(seed), "steel-seeded.toml"));
  RunStore store(dir);
  SweepEngine engine(*rig, store, "steel-seeded", [](const std::string&, const json&) {});
  SweepPlan plan;
  plan.amplitude_m = 0.026e-3;
  for (double f = 60 + grid_offset_hz; f <= 200; f += 10) plan.frequencies_hz.push_back(f);
  plan.dwell_s = 2.0;
  plan.settle_s = 1.0;
  if (!engine.start(plan, {"coverage", "in-process"})) return std::nullopt;
  engine.join();
  const json run = engine.status()["run"];
  std::filesystem::remove_all(dir);
  const json& t = run["transitions"];
  if (run["state"] != "complete" || !t["f1_hz"].is_number() || !t["f1_err_hz"].is_number()) return std::nullopt;
  return Estimate{t["f1_hz"].get<double>(), t["f1_err_hz"].get<double>()};
}

}  // namespace

TEST(F1Coverage, TheReportedErrorCoversTheTrueF1AsOftenAsItClaims) {
  const double truth = std::sqrt(9.81 / 0.026e-3) / (2.0 * std::numbers::pi);  // 97.75 Hz
  constexpr int runs = 40;
  int covered = 0, found = 0;
  double mean_err = 0;
  std::ostringstream misses;
  for (int k = 0; k < runs; ++k) {
    const double offset = 10.0 * static_cast<double>(k) / runs;  // the truth at every place in a bracket
    const auto e = f1_of_run(1000 + k, offset);
    if (!e) continue;
    ++found;
    mean_err += e->err;
    if (std::fabs(e->f1 - truth) <= e->err) {
      ++covered;
    } else {
      misses << " [offset " << offset << " Hz: " << e->f1 << " +- " << e->err << "]";
    }
  }
  ASSERT_EQ(found, runs) << "every run finds f1";
  mean_err /= found;
  const double fraction = static_cast<double>(covered) / found;
  const double tolerance = 3.0 * std::sqrt(0.68 * 0.32 / found);  // 0.22 for 40 runs
  RecordProperty("coverage", std::to_string(fraction));
  std::printf("f1 coverage: %d of %d runs (%.2f), mean error %.2f Hz, truth %.2f Hz\n", covered, found, fraction,
              mean_err, truth);
  EXPECT_GE(fraction, 0.68 - tolerance) << "f1 +- err misses the true f1 too often:" << misses.str();
  EXPECT_LT(mean_err, 10.0) << "an error wider than the grid spacing says nothing";
}
