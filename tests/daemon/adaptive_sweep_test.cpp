// The adaptive sweep on the surrogate rig, through the sweep engine (no sockets): it finds f1
// and f2 within their tolerances for three materials and three amplitudes with fewer points
// than a grid fine enough for them, says why it chose each point, and says "not found" (with
// why) on a flat curve and on a curve at the encoder's noise floor instead of inventing one.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>

#include "rheovane/daemon/adaptive_sweep.hpp"
#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/storage.hpp"
#include "rheovane/daemon/sweep_engine.hpp"
#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/surrogate_model.hpp"

using namespace rheovane;
using namespace rheovane::daemon;

namespace {

// f1 and f2 of the surrogate's noise-free curve, as detect_transitions defines them (the
// crossings of 0.1 and 0.5 omega_max), on a 0.01 Hz scan.
struct Truth {
  double f1 = 0.0, f2 = 0.0;
};

Truth truth_of(const sim::SurrogateParams& p, double a_m, double motor_v) {
  const double f1th = sim::onset_frequency_hz(a_m, p.g);
  std::vector<double> f, w;
  for (double x = 0.5 * f1th; x < 10.0 * f1th; x += 0.01) {
    f.push_back(x);
    w.push_back(sim::steady_omega(p, x, a_m, motor_v));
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

std::string scene_text(const std::string& material, const std::string& extra = "") {
  std::ostringstream os;
  os << "[scene]\nmodel='surrogate'\npace=0.0\nseed=7\n[material]\nname='" << material << "'\n" << extra;
  return os.str();
}

struct Rig {
  std::filesystem::path dir;
  sim::Scene scene;
  std::unique_ptr<hal::Rig> rig;
  std::unique_ptr<RunStore> store;
  std::unique_ptr<SweepEngine> engine;

  Rig(const std::string& name, const std::string& text) : scene(sim::parse_scene(text, "adaptive-test.toml")) {
    dir = std::filesystem::temp_directory_path() / ("rheovane-adaptive-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    rig = sim::make_virtual_rig(scene);
    store = std::make_unique<RunStore>(dir);
    engine = std::make_unique<SweepEngine>(*rig, *store, "adaptive-test", [](const std::string&, const json&) {});
  }
  ~Rig() {
    engine.reset();
    std::filesystem::remove_all(dir);
  }
  json run(const SweepPlan& plan) {
    EXPECT_TRUE(engine->start(plan, {"tester", "in-process", ""}));
    engine->join();
    return engine->status()["run"];
  }
};

// The coarse pass rheovane gives a range without a step (daemon/src/api.cpp).
constexpr int coarse_points = 8;

SweepPlan adaptive_plan(double a_mm, double lo, double hi, double tol_f1, double tol_f2, int max_points = 60) {
  SweepPlan p;
  p.amplitude_m = a_mm * 1e-3;
  for (int i = 0; i < coarse_points; ++i)
    p.frequencies_hz.push_back(std::round((lo + (hi - lo) * i / (coarse_points - 1.0)) * 100.0) / 100.0);
  p.dwell_s = 2.0;
  p.settle_s = 1.0;
  p.adaptive = AdaptiveSpec{{{TransitionTarget::f1, tol_f1}, {TransitionTarget::f2, tol_f2}}, max_points, 0.0};
  return p;
}

const json& target(const json& run, const std::string& name) {
  for (const auto& t : run["adaptive"]["targets"])
    if (t["target"] == name) return t;
  static const json none;
  return none;
}

struct Case {
  std::string material;
  double a_mm;
  // omega falls slowly to f2 (glass at 14 um: over ~300 Hz to f2 near 660 Hz), so one point's
  // noise alone moves f2 by about the tolerance: the plan may stop noise-limited, and must then
  // say so, with an error that covers the truth (docs/performance/plans.md).
  bool wide_f2 = false;
};

class AdaptiveOnSurrogate : public testing::TestWithParam<Case> {};

TEST_P(AdaptiveOnSurrogate, FindsF1AndF2WithinTolerance) {
  const Case c = GetParam();
  Rig rig(c.material + std::to_string(static_cast<int>(c.a_mm * 1000)), scene_text(c.material));
  const sim::SurrogateParams params = sim::surrogate_params_from(rig.scene);
  const Truth truth = truth_of(params, c.a_mm * 1e-3, 3.0);
  const double f1th = sim::onset_frequency_hz(c.a_mm * 1e-3, params.g);
  const double tol_f1 = 2.0, tol_f2 = 5.0;
  const json run = rig.run(adaptive_plan(c.a_mm, 0.6 * f1th, std::min(1000.0, 1.35 * truth.f2), tol_f1, tol_f2));
  ASSERT_EQ(run["state"], "complete") << run.dump();
  const json& f1 = target(run, "f1");
  const json& f2 = target(run, "f2");
  const bool honest_stop = c.wide_f2 && run["adaptive"]["stopped"] == "noise_limited" && f2["status"] == "noise_limited";
  if (!honest_stop) {
    ASSERT_EQ(run["adaptive"]["stopped"], "tolerance") << run["adaptive"].dump();
    ASSERT_EQ(f2["status"], "found") << run["adaptive"].dump();
    EXPECT_LE(f2["error_hz"].get<double>(), tol_f2);
  } else {
    EXPECT_NE(f2.value("why", std::string()).find("noise"), std::string::npos) << f2.dump();
  }
  ASSERT_EQ(f1["status"], "found") << run["adaptive"].dump();
  // Within the error it states, against the model's own f1 and f2 (2 sigma: the error is a
  // standard error).
  EXPECT_NEAR(f1["value_hz"].get<double>(), truth.f1, 2.0 * tol_f1) << "truth f1 " << truth.f1;
  EXPECT_NEAR(f2["value_hz"].get<double>(), truth.f2, 2.0 * std::max(tol_f2, f2["error_hz"].get<double>()))
      << "truth f2 " << truth.f2;
  EXPECT_LE(f1["error_hz"].get<double>(), tol_f1);
  // The run's transitions are the adaptive plan's.
  EXPECT_DOUBLE_EQ(run["transitions"]["f1_hz"].get<double>(), f1["value_hz"].get<double>());
  EXPECT_DOUBLE_EQ(run["transitions"]["f2_hz"].get<double>(), f2["value_hz"].get<double>());
  // At most half the points of a uniform grid whose bracket meets the f1 tolerance (step
  // 2 x tol) over the same range.
  const double span = std::min(1000.0, 1.35 * truth.f2) - 0.6 * f1th;
  EXPECT_LT(run["points"].size(), span / (2.0 * tol_f1) / 2.0) << run["adaptive"].dump();
  // Every point says why it was chosen: the coarse pass first, then secant steps and bisections
  // (and repeats).
  const json& pts = run["points"];
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::string why = pts[i]["reason"];
    if (i < coarse_points) EXPECT_EQ(why.rfind("coarse pass", 0), 0u) << why;
    else EXPECT_TRUE(why.rfind("secant step", 0) == 0 || why.rfind("bisect", 0) == 0 || why.rfind("repeat", 0) == 0) << why;
  }
  std::cout << c.material << " A=" << c.a_mm << " mm: " << pts.size() << " points, rig " << run["adaptive"]["rig_time_s"]
            << " s; f1 " << f1["value_hz"] << " +- " << f1["error_hz"] << " (truth " << truth.f1 << "), f2 "
            << f2["value_hz"] << " +- " << f2["error_hz"] << " (truth " << truth.f2 << ")\n";
}

INSTANTIATE_TEST_SUITE_P(ThreeMaterialsThreeAmplitudes, AdaptiveOnSurrogate,
                         testing::Values(Case{"steel", 0.014}, Case{"steel", 0.026}, Case{"steel", 0.053},
                                         Case{"glass", 0.014, true}, Case{"glass", 0.026}, Case{"glass", 0.053},
                                         Case{"delrin", 0.014}, Case{"delrin", 0.026}, Case{"delrin", 0.053}),
                         [](const testing::TestParamInfo<Case>& p) {
                           return p.param.material + "_" + std::to_string(static_cast<int>(p.param.a_mm * 1000)) + "um";
                         });

TEST(AdaptiveSweep, FlatCurveSaysNotFoundWithWhy) {
  // Below the motor's stiction voltage the vane never turns: omega is 0 at every frequency.
  Rig rig("flat", scene_text("steel"));
  SweepPlan plan = adaptive_plan(0.026, 60, 480, 2.0, 5.0);
  plan.motor_voltage_v = 0.3;
  const json run = rig.run(plan);
  ASSERT_EQ(run["state"], "complete") << run.dump();
  EXPECT_EQ(run["adaptive"]["stopped"], "not_found") << run["adaptive"].dump();
  // Nothing to refine on a flat curve: the coarse pass, then its midpoints once (a peak
  // narrower than the coarse spacing would have shown there), then the verdict.
  EXPECT_EQ(run["points"].size(), static_cast<std::size_t>(2 * coarse_points - 1)) << run["adaptive"].dump();
  for (std::size_t i = coarse_points; i < run["points"].size(); ++i)
    EXPECT_EQ(run["points"][i]["reason"].get<std::string>().rfind("coarse pass 2 (midpoints", 0), 0u) << run["points"][i];
  for (const char* name : {"f1", "f2"}) {
    const json& t = target(run, name);
    EXPECT_EQ(t["status"], "not_found") << t.dump();
    EXPECT_TRUE(t["value_hz"].is_null());
    EXPECT_NE(t.value("why", std::string()).find("motion"), std::string::npos) << t.dump();
  }
  EXPECT_TRUE(run["transitions"]["f1_hz"].is_null());
  EXPECT_NE(run["transitions"]["note"].get<std::string>().find("adaptive: stopped (not_found)"), std::string::npos);
}

TEST(AdaptiveSweep, CurveAtTheNoiseFloorIsNotInvented) {
  // omega_max = 0.0013 rad/s: over a 2 s dwell the vane turns about two encoder counts, so the
  // curve is quantisation and fluctuation. Whatever the plan concludes, it may not claim a
  // transition within tolerance that is not there.
  Rig rig("noisy", scene_text("steel", "[surrogate]\nb_rad_s_per_mm = 0.05\nomega_noise_rel = 1.0\n"));
  const sim::SurrogateParams params = sim::surrogate_params_from(rig.scene);
  const Truth truth = truth_of(params, 0.026e-3, 3.0);
  const json run = rig.run(adaptive_plan(0.026, 60, 480, 2.0, 5.0, 30));
  ASSERT_EQ(run["state"], "complete") << run.dump();
  EXPECT_NE(run["adaptive"]["stopped"], "tolerance") << run["adaptive"].dump();
  for (const auto& [name, f] : {std::pair{"f1", truth.f1}, std::pair{"f2", truth.f2}}) {
    const json& t = target(run, name);
    if (t["status"] == "found") {
      EXPECT_NEAR(t["value_hz"].get<double>(), f, 2.0 * t["tolerance_hz"].get<double>()) << t.dump();
    } else {
      EXPECT_FALSE(t.value("why", std::string()).empty()) << t.dump();
    }
  }
  EXPECT_LE(run["points"].size(), 30u);
}

TEST(AdaptiveSweep, StopsAtTheRigTimeBudget) {
  Rig rig("budget", scene_text("steel"));
  SweepPlan plan = adaptive_plan(0.026, 60, 480, 0.1, 0.1);
  plan.adaptive->max_minutes = 1.0;
  const json run = rig.run(plan);
  ASSERT_EQ(run["state"], "complete") << run.dump();
  EXPECT_EQ(run["adaptive"]["stopped"], "time_budget") << run["adaptive"].dump();
  EXPECT_LE(run["adaptive"]["rig_time_s"].get<double>(), 60.0);
  EXPECT_GE(run["adaptive"]["rig_time_s"].get<double>(), 50.0) << "it used the budget";
}

TEST(AdaptiveSweep, ReasonsAreInTheRunFile) {
  Rig rig("file", scene_text("steel"));
  const json run = rig.run(adaptive_plan(0.026, 60, 480, 4.0, 10.0, 20));
  ASSERT_EQ(run["state"], "complete");
  const auto stored = rig.store->load(run["id"]);
  ASSERT_TRUE(stored);
  ASSERT_EQ((*stored)["points"].size(), run["points"].size());
  for (std::size_t i = 0; i < run["points"].size(); ++i) {
    EXPECT_EQ((*stored)["points"][i]["reason"], run["points"][i]["reason"]);
    EXPECT_FALSE((*stored)["points"][i]["reason"].get<std::string>().empty());
  }
  EXPECT_EQ((*stored)["adaptive"]["stopped"], run["adaptive"]["stopped"]);
  EXPECT_EQ((*stored)["plan"]["adaptive"]["tolerance_hz"]["f2"], 10.0);
  // The plan read back is the plan that ran.
  const SweepPlan back = plan_from_json((*stored)["plan"]);
  ASSERT_TRUE(back.adaptive);
  EXPECT_EQ(back.adaptive->targets.size(), 2u);
  EXPECT_EQ(back.adaptive->max_points, 20);
}

// What sweep.start refuses in an adaptive object, and what it makes of a range without a step.
std::string refusal(const json& params) {
  try {
    (void)parse_sweep_params(params, DaemonConfig{});
  } catch (const jsonrpc::RpcError& e) {
    EXPECT_EQ(e.code(), jsonrpc::code::invalid_params);
    return e.what();
  }
  return "";
}

TEST(AdaptiveParams, ValidatedAtStartWithMessagesThatSayWhatToDo) {
  const json base = {{"amplitude_mm", 0.026}, {"start_hz", 60}, {"stop_hz", 480}};
  auto with = [&](const json& a) {
    json p = base;
    p["adaptive"] = a;
    return p;
  };
  const SweepPlan plan = parse_sweep_params(with({{"targets", {"f1", "f2"}}, {"tolerance_hz", {{"f1", 2}, {"f2", 5}}}}), {});
  ASSERT_TRUE(plan.adaptive);
  EXPECT_EQ(plan.frequencies_hz.size(), static_cast<std::size_t>(coarse_points)) << "a range without a step: an 8-point coarse pass";
  EXPECT_DOUBLE_EQ(plan.adaptive->targets[1].tolerance_hz, 5.0);
  EXPECT_NE(refusal(with({{"tolerence_hz", 2}})).find("did you mean 'tolerance_hz'"), std::string::npos);
  EXPECT_NE(refusal(with({{"targets", {"f3"}}})).find("not one of f1, f_max, f2"), std::string::npos);
  EXPECT_NE(refusal(with({{"targets", {"f1", "f1"}}})).find("twice"), std::string::npos);
  EXPECT_NE(refusal(with({{"tolerance_hz", 0}})).find("must be in [0.05"), std::string::npos);
  EXPECT_NE(refusal(with({{"tolerance_hz", {{"f1", 2}}}})).find("no tolerance for target f2"), std::string::npos);
  EXPECT_NE(refusal(with({{"max_points", 5}})).find("the coarse pass"), std::string::npos);
  EXPECT_NE(refusal(with({{"max_minutes", -1}})).find("max_minutes"), std::string::npos);
  json repeated = with(json::object());
  repeated["repeats"] = 3;
  EXPECT_NE(refusal(repeated).find("repeats points itself"), std::string::npos);
}

}  // namespace
