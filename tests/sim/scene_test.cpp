#include <gtest/gtest.h>

#include "rheovane/sim/rig_factory.hpp"
#include "rheovane/sim/scene.hpp"

using namespace rheovane::sim;

TEST(Scene, LoadsShippedScenesWithTheirMaterials) {
  for (const char* m : {"steel", "glass", "delrin"}) {
    const Scene s = load_scene(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/surrogate-" + m + ".toml");
    EXPECT_EQ(s.model, "surrogate");
    EXPECT_EQ(s.material.name, m);
    EXPECT_NE(make_virtual_rig(s), nullptr);
  }
}

TEST(Scene, SeedMassesPerMaterial) {
  EXPECT_DOUBLE_EQ(material_by_name("steel").grain_mass_kg, 0.267e-3);
  EXPECT_DOUBLE_EQ(material_by_name("glass").grain_mass_kg, 0.0854e-3);
  EXPECT_DOUBLE_EQ(material_by_name("delrin").grain_mass_kg, 0.0462e-3);
}

TEST(Scene, MissingModelIsAClearError) {
  try {
    parse_scene("[scene]\nname='x'\n", "x.toml");
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("model"), std::string::npos);
  }
}

TEST(Scene, UnknownModelListsKnownOnes) {
  const Scene s = parse_scene("[scene]\nmodel='quantum'\n", "q.toml");
  try {
    make_virtual_rig(s);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("surrogate"), std::string::npos);
  }
}

TEST(Scene, BadTomlNamesTheLine) {
  try {
    parse_scene("[scene]\nmodel = = 3\n", "bad.toml");
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.toml:2"), std::string::npos) << e.what();
  }
}

TEST(Scene, OutOfRangeValueNamesKeyAndRange) {
  const Scene s = parse_scene("[scene]\nmodel='surrogate'\n[sensors]\nlaser_rate_hz = -5\n", "r.toml");
  try {
    make_virtual_rig(s);
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("sensors.laser_rate_hz"), std::string::npos) << e.what();
  }
}

TEST(Scene, AKeyTheSurrogateDoesNotReadIsRefusedNotIgnored) {
  // f2_over_f1 misspelt: silently running the default f2 would give a wrong recovery frequency.
  const Scene s = parse_scene("[scene]\nmodel='surrogate'\n[surrogate]\nf2_over_f = 5.0\n", "typo.toml");
  try {
    make_virtual_rig(s);
    FAIL() << "expected SceneError";
  } catch (const SceneError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("typo.toml"), std::string::npos) << what;
    EXPECT_NE(what.find("'surrogate.f2_over_f'"), std::string::npos) << what;
  }
  // The shipped spelling builds.
  EXPECT_NO_THROW(make_virtual_rig(parse_scene("[scene]\nmodel='surrogate'\n[surrogate]\nf2_over_f1 = 5.0\n", "ok.toml")));
}

TEST(Scene, UnknownMaterialIsRefused) {
  EXPECT_THROW(parse_scene("[scene]\nmodel='surrogate'\n[material]\nname='sand'\n", "m.toml"), SceneError);
}
