// Hard cases of issue 4: each is stable or refused with a clear message, never a NaN in the output.
// Stiff contacts (e = 0.99 with the seed's gamma_n), f = 20 f1, A = 0, F x 100, overlapping starts,
// N = 1 and N = 0.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"
#include "rheovane/dem/system.hpp"
#include "test_util.hpp"

using namespace rheovane::dem;

namespace {

toml::table small_box(int grains) {
  toml::table t = toml::parse(R"(
    [dem]
    geometry = "seed_box"
    [drive]
    amplitude = 0.1
    frequency = 2.0
  )");
  apply_override(t, "box.grains=" + std::to_string(grains));
  return t;
}

void expect_finite(const Snapshot& s) {
  for (double v : {s.t, s.e_tra_per_grain, s.e_rot_per_grain, s.coordination, s.max_overlap, s.ledger.injected,
                   s.ledger.dissipated_boundary, s.ledger.dissipated_bulk, s.ledger.energy}) {
    EXPECT_TRUE(std::isfinite(v));
  }
}

// Runs `steps` and reports "ok" or the refusal text; the state observed is finite either way.
std::string run_or_refusal(toml::table t, std::uint64_t steps) {
  try {
    DemScene s = build_dem_scene(t, 1);
    settle_and_start_drive(s);
    try {
      s.system->run(steps);
    } catch (const DemRefusal& e) {
      return e.what();
    }
    expect_finite(s.system->snapshot());
    for (const Vec3& p : s.system->positions()) EXPECT_TRUE(finite(p));
    return "ok";
  } catch (const DemRefusal& e) {
    return e.what();
  }
}

}  // namespace

TEST(HardCases, StiffContactAtTheSeedTimestepIsRefusedNamingTheContactAndTheDt) {
  toml::table t = small_box(50);
  apply_override(t, "contact.e_g=0.99");
  try {
    build_dem_scene(t, 1);
    FAIL() << "e = 0.99 with gamma_n = 50 at dt = 5e-4 must be refused";
  } catch (const DemRefusal& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("grain-grain"), std::string::npos) << m;
    EXPECT_NE(m.find("needs dt <="), std::string::npos) << m;
    EXPECT_NE(m.find("omega0*dt"), std::string::npos) << m;
  }
}

TEST(HardCases, StiffContactRunsWithAnAutomaticTimestep) {
  toml::table t = small_box(50);
  apply_override(t, "contact.e_g=0.99");
  apply_override(t, "contact.e_b=0.99");
  apply_override(t, "dem.dt=\"auto\"");
  DemScene s = build_dem_scene(t, 1);
  EXPECT_LT(s.system->config().dt, 5e-4);
  for (const TimestepCheck& c : s.system->check_timestep()) EXPECT_TRUE(c.ok) << c.contact;
  s.system->run(500);
  expect_finite(s.system->snapshot());
}

TEST(HardCases, TwentyTimesTheFluidizationFrequencyRunsStably) {
  toml::table t = small_box(200);
  const double f1 = std::sqrt(10.0 / 0.1) / (2.0 * 3.141592653589793);
  apply_override(t, "drive.frequency=" + std::to_string(20.0 * f1));
  // The drive's peak speed stays far inside the skin and the contacts are resolved at the seed's
  // dt: this case must run (it did before the outcome was pinned), not merely "run or refuse".
  EXPECT_EQ(run_or_refusal(t, 2000), "ok");
}

TEST(HardCases, ZeroAmplitudeIsStable) {
  toml::table t = small_box(200);
  apply_override(t, "drive.amplitude=0");
  EXPECT_EQ(run_or_refusal(t, 2000), "ok");
}

TEST(HardCases, HundredfoldProbeForceIsRefusedForOutrunningTheSkin) {
  toml::table t = small_box(200);
  apply_override(t, "box.probe_force=50000");
  // The probe's body is pushed past half the neighbour skin per step within ~50 steps: the skin
  // watchdog must refuse it, naming the atom, the skin and what to change (not an overlap later).
  const std::string r = run_or_refusal(t, 2000);
  EXPECT_NE(r.find("(body member) moves |v|*dt ="), std::string::npos) << r;
  EXPECT_NE(r.find("more than half the neighbour skin (0.125): contacts could be missed"), std::string::npos) << r;
  EXPECT_NE(r.find("enlarge [dem] skin"), std::string::npos) << r;
}

TEST(HardCases, DeeplyOverlappingGrainsAreRefusedAtStepZero) {
  SystemConfig c = test::isolated_config(2e5, 50.0, 5e-4);
  System s(c);
  s.add_grain({0.0, 0.0, 0.0}, {}, 0.5, 1.0);
  s.add_grain({0.7, 0.0, 0.0}, {}, 0.5, 1.0);  // 30% of d
  try {
    s.finalize();
    FAIL() << "a 30% overlap must be refused";
  } catch (const DemRefusal& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("atoms 0 and 1"), std::string::npos) << m;
    EXPECT_NE(m.find("step 0"), std::string::npos) << m;
  }
}

TEST(HardCases, SlightlyOverlappingGrainsSeparateWithAWarning) {
  SystemConfig c = test::isolated_config(2e5, 50.0, 5e-4);
  System s(c);
  s.add_grain({0.0, 0.0, 0.0}, {}, 0.5, 1.0);
  s.add_grain({0.95, 0.0, 0.0}, {}, 0.5, 1.0);  // 5% of d: above the 2% warning, below the 10% stop
  s.finalize();
  s.run(1000);
  EXPECT_FALSE(s.warnings().empty());
  EXPECT_GT(s.positions()[1].x - s.positions()[0].x, 1.0);
  expect_finite(s.snapshot());
}

TEST(HardCases, SingleGrainAndEmptyBoxRun) {
  for (int n : {1, 0}) {
    toml::table t = small_box(n);
    EXPECT_EQ(run_or_refusal(t, 1000), "ok") << n;
    DemScene s = build_dem_scene(t, 1);
    s.system->run(10);
    const Snapshot snap = s.system->snapshot();
    expect_finite(snap);
    if (n == 0) {
      EXPECT_EQ(snap.coordination, 0.0);
    }
  }
}
