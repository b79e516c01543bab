// The plan queue without threads or sockets: order, edits, state transitions, the file's round
// trip (an item current at a crash comes back interrupted), a damaged file refused, the plan
// checks at queue.add and the amplitude series' fits on made-up runs.
#include "rheovane/daemon/queue_core.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "rheovane/analysis/transitions.hpp"
#include "rheovane/daemon/api.hpp"
#include "rheovane/daemon/calibration.hpp"
#include "rheovane/daemon/plan_kinds.hpp"
#include "rheovane/daemon/queue_store.hpp"
#include "rheovane/protocols/jsonrpc.hpp"

using namespace rheovane::daemon;
using rheovane::jsonrpc::RpcError;

namespace {

QueueItem sweep_item(const std::string& by = "alice", double estimate_s = 10.0) {
  QueueItem i;
  i.kind = PlanKind::sweep;
  i.plan = {{"kind", "sweep"}, {"params", {{"amplitude_mm", 0.026}, {"start_hz", 60}, {"stop_hz", 200}}}};
  i.added_by = by;
  i.estimate_s = estimate_s;
  i.steps = 1;
  return i;
}

std::vector<std::string> ids(const PlanQueue& q) {
  std::vector<std::string> v;
  for (const auto& i : q.pending()) v.push_back(i.id);
  return v;
}

int code_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const RpcError& e) {
    return e.code();
  }
  return 0;
}

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("rheovane-queue-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

DaemonConfig config() {
  DaemonConfig c;
  c.sweep.dwell_s = 2.0;
  c.sweep.settle_s = 1.0;
  return c;
}

json sweep_params() {
  return {{"amplitude_mm", 0.026}, {"start_hz", 60}, {"stop_hz", 200}, {"step_hz", 20}, {"dwell_s", 2}, {"settle_s", 1}};
}

}  // namespace

TEST(PlanQueue, AddsInOrderAtAPositionAndGivesIdsThatAreNeverReused) {
  PlanQueue q;
  q.add(sweep_item(), std::nullopt);
  q.add(sweep_item(), std::nullopt);
  q.add(sweep_item(), 0);
  EXPECT_EQ(ids(q), (std::vector<std::string>{"q-3", "q-1", "q-2"}));
  q.remove("q-3");
  EXPECT_EQ(q.add(sweep_item(), std::nullopt).id, "q-4");
  EXPECT_EQ(code_of([&] { q.add(sweep_item(), 9); }), rheovane::jsonrpc::code::invalid_params);
}

TEST(PlanQueue, MovesAndRemovesOnlyPendingItems) {
  PlanQueue q;
  for (int i = 0; i < 4; ++i) q.add(sweep_item(), std::nullopt);
  q.move("q-4", 0);
  q.move("q-1", 3);
  EXPECT_EQ(ids(q), (std::vector<std::string>{"q-4", "q-2", "q-3", "q-1"}));
  EXPECT_EQ(code_of([&] { q.move("q-2", 4); }), rheovane::jsonrpc::code::invalid_params);
  ASSERT_NE(q.begin_next("t0"), nullptr);  // q-4 runs
  EXPECT_EQ(q.current()->state, ItemState::running);
  EXPECT_EQ(code_of([&] { q.remove("q-4"); }), rheovane::jsonrpc::code::busy);
  EXPECT_EQ(code_of([&] { q.move("q-4", 0); }), rheovane::jsonrpc::code::busy);
  EXPECT_EQ(code_of([&] { q.remove("q-9"); }), rheovane::jsonrpc::code::not_found);
  q.finish_current(ItemState::complete, "1 run complete", "t1");
  EXPECT_EQ(code_of([&] { q.remove("q-4"); }), rheovane::jsonrpc::code::invalid_params);  // finished: kept
  EXPECT_EQ(q.clear(), 3u);
  EXPECT_TRUE(q.pending().empty());
  ASSERT_EQ(q.history().size(), 1u);
  EXPECT_EQ(q.history()[0].state, ItemState::complete);
}

TEST(PlanQueue, RunsInOrderAndAnOperatorStepWaits) {
  PlanQueue q;
  q.add(sweep_item(), std::nullopt);
  QueueItem op;
  op.kind = PlanKind::operator_step;
  op.plan = {{"kind", "operator"}, {"message", "load glass beads, then continue"}};
  q.add(op, std::nullopt);
  EXPECT_EQ(q.begin_next("t0")->id, "q-1");
  EXPECT_EQ(q.begin_next("t0"), nullptr);  // one at a time
  q.finish_current(ItemState::complete, "", "t1");
  const QueueItem* step = q.begin_next("t2");
  ASSERT_NE(step, nullptr);
  EXPECT_EQ(step->state, ItemState::waiting);
  EXPECT_THROW(q.finish_current(ItemState::running, "", "t3"), std::logic_error);
}

TEST(PlanQueue, IsBoundedAndSaysWhatToDo) {
  PlanQueue q(2);
  q.add(sweep_item(), std::nullopt);
  q.add(sweep_item(), std::nullopt);
  try {
    q.add(sweep_item(), std::nullopt);
    FAIL() << "a third item was accepted";
  } catch (const RpcError& e) {
    EXPECT_NE(std::string(e.what()).find("max_items = 2"), std::string::npos) << e.what();
  }
}

TEST(QueueStore, RoundTripKeepsOrderAndHistoryAndMarksTheCurrentItemInterrupted) {
  const auto dir = temp_dir("roundtrip");
  PlanQueue q;
  for (int i = 0; i < 3; ++i) q.add(sweep_item(i == 1 ? "bob" : "alice", 10.0 * (i + 1)), std::nullopt);
  q.begin_next("2026-12-17T01:00:00Z");
  q.current()->run_ids.push_back("run-1");
  q.finish_current(ItemState::complete, "1 run complete", "2026-12-17T01:01:00Z");
  q.begin_next("2026-12-17T01:02:00Z");
  q.current()->run_ids.push_back("run-2");  // the daemon dies here
  save_queue(queue_file_path(dir), q);

  PlanQueue back = load_queue(queue_file_path(dir), {});
  EXPECT_EQ(ids(back), (std::vector<std::string>{"q-3"}));
  EXPECT_EQ(back.current(), nullptr);
  ASSERT_EQ(back.history().size(), 2u);
  EXPECT_EQ(back.history()[0].state, ItemState::complete);
  EXPECT_EQ(back.history()[0].run_ids, std::vector<std::string>{"run-1"});
  EXPECT_EQ(back.history()[1].id, "q-2");
  EXPECT_EQ(back.history()[1].state, ItemState::interrupted);
  EXPECT_EQ(back.history()[1].added_by, "bob");
  EXPECT_EQ(back.pending()[0].estimate_s, 30.0);
  EXPECT_EQ(back.add(sweep_item(), std::nullopt).id, "q-4");  // ids continue
  EXPECT_FALSE(std::filesystem::exists(queue_file_path(dir).string() + ".tmp"));
  std::filesystem::remove_all(dir);
}

TEST(QueueStore, NoFileIsAnEmptyQueueButADamagedOneIsRefusedAndKept) {
  const auto dir = temp_dir("damaged");
  EXPECT_TRUE(load_queue(queue_file_path(dir), {}).pending().empty());
  for (const std::string& text : {std::string("{\"format\": \"rheovane-queue\", \"version\": 1, \"next_id\": 3, \"pend"),
                                  std::string("{\"format\": \"rheovane-queue\", \"version\": 1, \"next_id\": 3, \"pending\": "
                                              "[{\"id\": \"q-1\", \"kind\": \"sweap\", \"state\": \"pending\"}]}")}) {
    std::ofstream(queue_file_path(dir)) << text;
    try {
      (void)load_queue(queue_file_path(dir), {});
      FAIL() << "a damaged queue file was read: " << text;
    } catch (const QueueFileError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(queue_file_path(dir).string()), std::string::npos) << m;
      EXPECT_NE(m.find("move it aside"), std::string::npos) << m;
    }
    std::ifstream in(queue_file_path(dir));
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), text);  // not emptied
  }
  std::filesystem::remove_all(dir);
}

TEST(QueueOptions, ReadsTheQueueTableAndRefusesNonsense) {
  EXPECT_EQ(parse_queue_options("[queue]\nmax_items = 5\n", "t.toml").max_items, 5u);
  EXPECT_EQ(parse_queue_options("", "t.toml").max_items, 1000u);
  EXPECT_THROW(parse_queue_options("[queue]\nmax_items = 0\n", "t.toml"), ConfigError);
}

TEST(PlanKinds, ASweepPlanIsCheckedAsSweepStartWouldWithTheSameMessage) {
  const DaemonConfig c = config();
  const ExpandedPlan plan = expand_plan({{"kind", "sweep"}, {"params", sweep_params()}}, c, {});
  ASSERT_EQ(plan.sweeps.size(), 1u);
  EXPECT_DOUBLE_EQ(plan.estimate_s, 8 * 3.0);  // 60..200 step 20: 8 points x (settle 1 + dwell 2)
  json bad = sweep_params();
  bad["amplitude_mm"] = 5.0;
  std::string sweep_start_message;
  try {
    parse_sweep_params(bad, c);
  } catch (const RpcError& e) {
    sweep_start_message = e.what();
  }
  try {
    expand_plan({{"kind", "sweep"}, {"params", bad}}, c, {});
    FAIL() << "an amplitude of 5 mm was accepted";
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), rheovane::jsonrpc::code::invalid_params);
    EXPECT_EQ(std::string(e.what()), sweep_start_message);
  }
}

TEST(PlanKinds, RefusesUnknownKindsKeysAndMisspeltSweepParameters) {
  const DaemonConfig c = config();
  auto message = [&](const json& plan, const std::vector<std::string>& names = {}) {
    try {
      expand_plan(plan, c, names);
    } catch (const RpcError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({{"kind", "sweeps"}}).find("not one of sweep, operator, repeats, amplitudes"), std::string::npos);
  EXPECT_NE(message({{"kind", "sweep"}, {"params", sweep_params()}, {"count", 3}}).find("plan.count"), std::string::npos);
  json typo = sweep_params();
  typo["dwel_s"] = 1;
  EXPECT_NE(
      message({{"kind", "sweep"}, {"params", typo}}, {"amplitude_mm", "start_hz", "stop_hz", "step_hz", "dwell_s", "settle_s"})
          .find("did you mean 'dwell_s'"),
      std::string::npos);
  EXPECT_NE(message({{"kind", "operator"}, {"message", ""}}).find("plan.message"), std::string::npos);
  EXPECT_NE(message({{"kind", "repeats"}, {"params", sweep_params()}, {"count", 1}}).find("count"), std::string::npos);
  json series = sweep_params();
  series.erase("amplitude_mm");
  EXPECT_NE(message({{"kind", "amplitudes"}, {"params", series}, {"amplitudes_mm", {0.02, 0.03}}}).find("3 to"),
            std::string::npos);
  EXPECT_NE(message({{"kind", "amplitudes"}, {"params", sweep_params()}, {"amplitudes_mm", {0.02, 0.03, 0.04}}})
                .find("leave amplitude_mm out"),
            std::string::npos);
  // Each amplitude of a series is checked: 0.5 mm at 200 Hz is far above the plate's acceleration limit.
  EXPECT_NE(message({{"kind", "amplitudes"}, {"params", series}, {"amplitudes_mm", {0.02, 0.03, 0.5}}}).find("invalid parameter"),
            std::string::npos);
}

TEST(PlanKinds, ACalibrationPlanIsCheckedAgainstTheTableThatDrivesTheShaker) {
  const DaemonConfig c = config();
  auto message = [&](const json& plan, const ShakerCalibrationSetup* setup) {
    try {
      expand_plan(plan, c, {}, setup);
    } catch (const RpcError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const json plan = {{"kind", "calibration"}, {"params", {{"frequencies_hz", {100, 300}}, {"dwell_s", 0.5}}}};
  EXPECT_NE(message(plan, nullptr).find("this rig has no shaker table to calibrate"), std::string::npos);
  ShakerCalibrationSetup setup;
  setup.driving = rheovane::drivers::CalibrationTable({{50.0, 0.01}, {500.0, 0.01}});
  setup.origin = "typed in";
  setup.laser_rate_hz = 1500.0;
  EXPECT_EQ(message(plan, &setup), "(accepted)");
  const ExpandedPlan e = expand_plan(plan, c, {}, &setup);
  EXPECT_EQ(e.kind, PlanKind::calibration);
  EXPECT_GT(e.estimate_s, 0.0);
  EXPECT_NE(message({{"kind", "calibration"}, {"params", {{"frequencies_hz", {600}}}}}, &setup).find("outside the table"),
            std::string::npos);
  setup.driving = rheovane::drivers::CalibrationTable({{50.0, 0.01}, {1000.0, 0.01}});
  EXPECT_NE(message({{"kind", "calibration"}, {"params", {{"frequencies_hz", {750}}}}}, &setup).find("Nyquist"),
            std::string::npos);
  EXPECT_NE(message({{"kind", "calibration"}, {"params", {{"frequencies_hz", {100}}, {"dwel_s", 1}}}}, &setup)
                .find("'plan.params.dwel_s': unknown (did you mean 'dwell_s'?)"),
            std::string::npos);
}

TEST(PlanKinds, APlanAsAWholeStaysInsideTheRunLimits) {
  DaemonConfig c = config();
  c.limits.max_run_hours = 0.01;  // 36 s; one sweep here takes 24 s
  EXPECT_NO_THROW(expand_plan({{"kind", "sweep"}, {"params", sweep_params()}}, c, {}));
  try {
    expand_plan({{"kind", "repeats"}, {"params", sweep_params()}, {"count", 2}}, c, {});
    FAIL() << "48 s of rig time passed a 36 s limit";
  } catch (const RpcError& e) {
    EXPECT_NE(std::string(e.what()).find("max_run_hours"), std::string::npos) << e.what();
  }
  EXPECT_EQ(duration_text(7500), "2 h 05 min");
  EXPECT_EQ(duration_text(200), "3 min 20 s");
}

namespace {

// A run as run.get gives it, with omega(f) = b A rise fall of the surrogate (no noise, 2 % errors).
json made_up_run(const std::string& id, double amplitude_mm, double b) {
  const double f1 = rheovane::analysis::theory_f1_hz(amplitude_mm * 1e-3);
  json points = json::array();
  for (double f = 30; f <= 700; f += 5) {
    const double x = f / f1;
    const double rise = x > 1 ? 1 - std::exp(-(x - 1) / 0.15) : 0.0;
    const double u = std::max(0.0, (x - 1.5) / 2.0);
    const double w = b * amplitude_mm * rise / (1 + std::pow(u, 4));
    points.push_back({{"frequency_hz", f}, {"omega_rad_s", w}, {"omega_err_rad_s", 0.02 * b * amplitude_mm}, {"status", "ok"}});
  }
  return {{"id", id}, {"plan", {{"amplitude_mm", amplitude_mm}, {"recovery_fraction", 0.5}}}, {"points", points}};
}

}  // namespace

TEST(PlanResults, TheAmplitudeSeriesRecoversBAndTheSquareRootLaw) {
  const json r = amplitudes_result({made_up_run("a", 0.02, 4.66), made_up_run("b", 0.026, 4.66), made_up_run("c", 0.035, 4.66)});
  const json& b = r["omega_max_vs_amplitude"];
  ASSERT_TRUE(b["ok"].get<bool>());
  EXPECT_NEAR(b["slope"].get<double>(), 4.66, 0.03 * 4.66);  // the curve's peak is 0.996 b A
  const json& k = r["f1_vs_theory"];
  EXPECT_NEAR(k["slope"].get<double>(), 1.0, 3 * k["slope_err_scaled"].get<double>() + 0.02);
  const json& p = r["f1_power_law"];
  EXPECT_NEAR(p["slope"].get<double>(), -0.5, 3 * p["slope_err_scaled"].get<double>());
  EXPECT_THROW(amplitudes_result({made_up_run("a", 0.02, 4.66)}), std::runtime_error);
}

TEST(PlanResults, RepeatsAverageTheNormalisedCurveWithItsSpread) {
  json a = made_up_run("a", 0.026, 4.66), b = made_up_run("b", 0.026, 4.66 * 1.2);
  const json r = repeats_result({a, b});
  EXPECT_EQ(r["realizations"].get<int>(), 2);
  bool checked = false;
  for (const auto& row : r["curve"]) {
    if (!row["omega_std_rad_s"].is_number() || row["omega_mean_rad_s"].get<double>() < 0.1) continue;
    // omega differs by 20 % between the two, omega / omega_max not at all.
    EXPECT_NEAR(row["omega_std_rad_s"].get<double>() / row["omega_mean_rad_s"].get<double>(), 0.2 / 1.1 / std::sqrt(2.0), 1e-6);
    EXPECT_NEAR(row["omega_over_omega_max_std"].get<double>(), 0.0, 1e-9);
    checked = true;
  }
  EXPECT_TRUE(checked);
  EXPECT_NEAR(r["relative_spread_flowing"].get<double>(), 0.2 / 1.1 / std::sqrt(2.0), 1e-6);
}
