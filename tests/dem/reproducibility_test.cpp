// Reproducibility and neighbour bookkeeping: a fixed seed gives bitwise-identical runs on one thread
// (and on two, run to run); two threads agree with one to round-off growth; contact history survives
// rebuilds and spatial sorting (sort every build vs never gives the same trajectory to round-off).
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

using namespace rheovane::dem;

namespace {

// A 300-grain driven box after `steps`.
DemScene run_scene(int threads, int sort_every, std::uint64_t steps, const char* simd,
                   const std::vector<std::string>& overrides) {
  toml::table t = toml::parse(R"(
    [dem]
    geometry = "seed_box"
    [box]
    grains = 300
    [drive]
    amplitude = 0.1
    frequency = 3.0
    [run]
    settle_time = 0.25
  )");
  apply_override(t, "dem.sort_every=" + std::to_string(sort_every));
  apply_override(t, std::string("dem.simd=\"") + simd + "\"");
  for (const std::string& o : overrides) apply_override(t, o);
  DemScene s = build_dem_scene(t, 11, threads);
  settle_and_start_drive(s);
  s.system->run(steps);
  return s;
}

// Positions by tag after `steps` of a 300-grain driven box.
std::vector<Vec3> run_box(int threads, int sort_every, std::uint64_t steps, const char* simd = "avx512",
                          const std::vector<std::string>& overrides = {}) {
  const DemScene s = run_scene(threads, sort_every, steps, simd, overrides);
  const auto pos = s.system->positions();
  const auto tags = s.system->tags();
  std::vector<Vec3> by_tag(pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i) by_tag[tags[i]] = pos[i];
  return by_tag;
}

double max_difference(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::sqrt(norm2(a[i] - b[i])));
  return m;
}

}  // namespace

TEST(Reproducibility, OneThreadIsBitwiseRepeatable) {
  const auto a = run_box(1, 20, 1000), b = run_box(1, 20, 1000);
  EXPECT_EQ(max_difference(a, b), 0.0);
}

TEST(Reproducibility, EveryContactLaneWidthGivesTheSameBits) {
  // The contact law runs 8 lanes wide (AVX-512) or 4 (AVX2) where the CPU has them, else 2 (x86-64
  // baseline); a run must not depend on which machine it ran on. (A level the CPU lacks falls back to
  // the widest it has, so there the comparison is of equal paths.)
  const auto baseline = run_box(1, 20, 1500, "baseline");
  EXPECT_EQ(max_difference(run_box(1, 20, 1500, "avx2"), baseline), 0.0);
  EXPECT_EQ(max_difference(run_box(1, 20, 1500, "avx512"), baseline), 0.0);
  EXPECT_EQ(max_difference(run_box(2, 20, 800, "avx512"), run_box(2, 20, 800, "baseline")), 0.0);
}

TEST(Reproducibility, EveryContactLaneWidthBooksTheSameLedger) {
  // The ledger's sums are formed in the pairs' order on every lane width (the eight-lane split of each
  // contact's dissipation into the boundary and bulk sums selects, never reorders): the same bits.
  const EnergyLedger baseline = run_scene(1, 20, 1500, "baseline", {}).system->ledger();
  const EnergyLedger wide = run_scene(1, 20, 1500, "avx512", {}).system->ledger();
  ASSERT_GT(baseline.dissipated_boundary, 0.0);
  ASSERT_GT(baseline.dissipated_bulk, 0.0);
  EXPECT_EQ(wide.dissipated_boundary, baseline.dissipated_boundary);
  EXPECT_EQ(wide.dissipated_bulk, baseline.dissipated_bulk);
  EXPECT_EQ(wide.injected, baseline.injected);
  EXPECT_EQ(wide.energy, baseline.energy);
}

TEST(Reproducibility, TheForceLoopsSkippedCandidatesNeverTouch) {
  // The inner list lets the scan skip slots that cannot touch yet; a slot skipped while it touches
  // would change the trajectory. An inner skin as wide as the neighbour skin (every slot scanned every
  // step) must give the same bits as the shipped one, and as one four times thinner (rebuilt far more
  // often). The driven box makes and breaks contacts throughout; two threads split the rows across
  // two lists.
  const std::vector<std::string> whole{"dem.inner_skin_fraction=1.0"}, thin{"dem.inner_skin_fraction=0.04"};
  const auto shipped = run_box(1, 20, 1500);
  EXPECT_EQ(max_difference(run_box(1, 20, 1500, "avx512", whole), shipped), 0.0);
  EXPECT_EQ(max_difference(run_box(1, 20, 1500, "avx512", thin), shipped), 0.0);
  EXPECT_EQ(max_difference(run_box(2, 20, 600, "avx512", whole), run_box(2, 20, 600)), 0.0);
}

TEST(Reproducibility, TwoThreadsAreRepeatableAndAgreeWithOne) {
  const auto a = run_box(2, 20, 300), b = run_box(2, 20, 300), one = run_box(1, 20, 300);
  EXPECT_EQ(max_difference(a, b), 0.0);
  EXPECT_LT(max_difference(a, one), 1e-8);
}

TEST(Reproducibility, HistorySurvivesSpatialSorting) {
  // Sorting renumbers grains; the tangential history must follow them. Without the transfer the two
  // runs would differ at the first sort by the size of a tangential spring force.
  const auto sorted = run_box(1, 1, 300), unsorted = run_box(1, 0, 300);
  EXPECT_LT(max_difference(sorted, unsorted), 1e-8);
}

TEST(Reproducibility, ALaneWidthKeyIsCheckedAndTheOldSpellingNamesItsReplacement) {
  auto build_with = [](const std::string& override_text) {
    toml::table t = toml::parse("[dem]\ngeometry = \"seed_box\"\n[box]\ngrains = 20\n");
    apply_override(t, override_text);
    return build_dem_scene(t, 1, 1);
  };
  try {
    (void)build_with("dem.simd=\"avx3\"");
    FAIL() << "an unknown lane width must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"avx512\", \"avx2\" or \"baseline\""), std::string::npos) << e.what();
  }
  try {
    (void)build_with("dem.wide_simd=false");
    FAIL() << "the old key must not be ignored";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("dem.simd"), std::string::npos) << e.what();
  }
  EXPECT_GT(build_with("dem.simd=\"baseline\"").system->grain_count(), 0u);
}
