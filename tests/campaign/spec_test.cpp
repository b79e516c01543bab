// The campaign spec: what a lab writes, what it expands into, and the errors a typo gets (file,
// line, key, what to do), before any point runs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "rheovane/campaign/point.hpp"
#include "rheovane/campaign/spec.hpp"

namespace rheovane::campaign {
namespace {

using ::testing::HasSubstr;

const std::filesystem::path kSpecPath = std::filesystem::path(RHEOVANE_SOURCE_DIR) / "scenes" / "campaigns" / "test.toml";

CampaignSpec parse(const std::string& body) {
  return parse_spec("scene = \"../dem-seed-box.toml\"\n" + body, kSpecPath);
}

std::string error_of(const std::string& text) {
  try {
    (void)parse_spec(text, kSpecPath);
  } catch (const SpecError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CampaignSpec, GridKeysCrossInFileOrderWithSeedsFastest) {
  const CampaignSpec s = parse("[grid]\n\"drive.frequency\" = [1.6, 2.4]\n\"contact.e_g\" = [0.9, 0.8, 0.7]\nseeds = [1, 2]\n");
  const std::vector<Point> p = expand(s);
  ASSERT_EQ(p.size(), 12u);
  EXPECT_EQ(p[0].label(), "drive.frequency=1.6 contact.e_g=0.9 seed=1");
  EXPECT_EQ(p[1].label(), "drive.frequency=1.6 contact.e_g=0.9 seed=2");
  EXPECT_EQ(p[2].label(), "drive.frequency=1.6 contact.e_g=0.8 seed=1");
  EXPECT_EQ(p[11].label(), "drive.frequency=2.4 contact.e_g=0.7 seed=2");
  EXPECT_EQ(s.x_key, "drive.frequency");  // the summary's axis: the frequency key
}

TEST(CampaignSpec, PairedKeysStepTogetherAndCrossTheGrid) {
  const CampaignSpec s = parse(
      "[grid]\n\"drive.f_over_f1\" = [1, 2]\n[[paired]]\n\"contact.e_g\" = [0.9, 0.7]\n\"contact.e_b\" = [0.7, 0.9]\n");
  const std::vector<Point> p = expand(s);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].label(), "drive.f_over_f1=1 contact.e_g=0.9 contact.e_b=0.7");
  EXPECT_EQ(p[1].label(), "drive.f_over_f1=1 contact.e_g=0.7 contact.e_b=0.9");
  EXPECT_EQ(p[3].label(), "drive.f_over_f1=2 contact.e_g=0.7 contact.e_b=0.9");
  EXPECT_EQ(s.x_key, std::string(kFOverF1));
}

TEST(CampaignSpec, DottedAndNestedKeysReadTheSame) {
  const CampaignSpec a = parse("[set]\n\"run.settle_time\" = 10\n");
  const CampaignSpec b = parse("[set]\nrun.settle_time = 10\n");
  ASSERT_EQ(a.set.size(), 1u);
  EXPECT_EQ(a.set[0].key, "run.settle_time");
  EXPECT_EQ(expand(a)[0].id, expand(b)[0].id);
}

TEST(CampaignSpec, TheIdentityChangesWithWhatDecidesAResultOnly) {
  const std::string grid = "[grid]\n\"contact.e_g\" = [0.9]\n";
  const std::string id = expand(parse(grid + "[stop]\ntime = 50\n"))[0].id;
  EXPECT_EQ(id, expand(parse("# a comment\n" + grid + "[stop]\ntime = 50\n"))[0].id);
  EXPECT_NE(id, expand(parse(grid + "[stop]\ntime = 60\n"))[0].id);
  EXPECT_NE(id, expand(parse(grid + "[set]\n\"run.settle_time\" = 3\n[stop]\ntime = 50\n"))[0].id);
  EXPECT_NE(id, expand(parse(grid + "[stop]\ntime = 50\n[transient]\nblock = 2\n"))[0].id);
}

TEST(CampaignSpec, TheSceneIsFoundBesideTheSpecOrInTheWorkingDirectory) {
  EXPECT_EQ(parse("").scene_path.filename(), "dem-seed-box.toml");
  const std::string e = error_of("scene = \"nowhere.toml\"\n");
  EXPECT_THAT(e, HasSubstr("test.toml:1: key 'scene': no scene file 'nowhere.toml'"));
  EXPECT_THAT(e, HasSubstr("working directory"));
}

TEST(CampaignSpec, ErrorsNameTheFileTheLineAndTheKey) {
  const std::string head = "scene = \"../dem-seed-box.toml\"\n";
  EXPECT_THAT(error_of(head + "[stpo]\ntime = 5\n"), HasSubstr("test.toml:2: key 'stpo': unknown top-level key"));
  EXPECT_THAT(error_of(head + "[stop]\ntiem = 5\n"), HasSubstr("test.toml:3: key 'stop.tiem': unknown key; expected one of: time"));
  EXPECT_THAT(error_of(head + "[stop]\ntime = -5\n"), HasSubstr("test.toml:3: key 'stop.time': -5 is outside"));
  EXPECT_THAT(error_of(head + "[grid]\n\"contact.e_g\" = 0.9\n"), HasSubstr("test.toml:3: key 'contact.e_g': a grid key takes a list"));
  EXPECT_THAT(error_of(head + "[grid]\n\"contact.e_g\" = []\n"), HasSubstr("the list is empty"));
  EXPECT_THAT(error_of(head + "[grid]\nseeds = [1.5]\n"), HasSubstr("key 'grid.seeds': seeds are integers"));
  EXPECT_THAT(error_of(head + "[paired]\n\"contact.e_g\" = [0.9, 0.7]\n\"contact.e_b\" = [0.9]\n"),
              HasSubstr("test.toml:4: key 'contact.e_b': paired keys step together"));
  EXPECT_THAT(error_of(head + "[set]\n\"contact.e_g\" = 0.9\n[grid]\n\"contact.e_g\" = [0.8]\n"), HasSubstr("is given twice"));
  EXPECT_THAT(error_of(head + "[grid]\n\"drive.frequency\" = [1]\n\"drive.f_over_f1\" = [2]\n"), HasSubstr("not both"));
  EXPECT_THAT(error_of(head + "[grid]\n\"contact.e_g\" = [0.9\n"), HasSubstr("not valid TOML"));
  EXPECT_THAT(error_of(head + "[summary]\nx = \"contact.e_g\"\n"), HasSubstr("key 'summary.x': 'contact.e_g' is not a [grid]"));
}

TEST(CampaignSpec, APointsSceneKeysAreCheckedBeforeAnythingRuns) {
  const CampaignSpec typo = parse("[grid]\n\"contact.eg\" = [0.9]\n");
  try {
    check_point(typo, expand(typo)[0]);
    FAIL() << "a misspelt scene key was accepted";
  } catch (const SpecError& e) {
    EXPECT_THAT(e.what(), HasSubstr("point 0 (contact.eg=0.9)"));
    EXPECT_THAT(e.what(), HasSubstr("'contact.eg'"));
  }
  const CampaignSpec range = parse("[grid]\n\"contact.e_g\" = [0.9, 1.5]\n");
  EXPECT_NO_THROW(check_point(range, expand(range)[0]));
  EXPECT_THROW(check_point(range, expand(range)[1]), SpecError);
}

}  // namespace
}  // namespace rheovane::campaign
