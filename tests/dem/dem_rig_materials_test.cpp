// The rig scenes for the seed's three materials: every material's contacts carry the same stiffness
// in SI (the 218 g plate is the same whatever the grains), each with its own restitution; and glass
// and delrin, which steel's reduced-unit stiffness left refused while settling, settle under the plate
// with overlaps below 1 % of d and run driven with the motor on.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "rheovane/dem/contact_law.hpp"
#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

using namespace rheovane;

namespace {

toml::table rig_scene(const std::string& material) {
  toml::table t = toml::parse_file(std::string(RHEOVANE_SOURCE_DIR) + "/scenes/dem-rig-steel.toml");
  dem::apply_override(t, "material.name=" + material);
  return t;
}

struct Expected {
  const char* material;
  double e;
};
constexpr Expected kMaterials[] = {{"steel", 0.8831}, {"glass", 0.92}, {"delrin", 0.85}};

}  // namespace

TEST(DemRigMaterials, EveryMaterialHasTheSameStiffnessInSiAndItsOwnRestitution) {
  for (const Expected& m : kMaterials) {
    toml::table t = rig_scene(m.material);
    dem::apply_override(t, "rig.grains=200");
    const dem::DemScene s = dem::build_dem_scene(t, 1);  // finalize() checks dt against every contact
    const dem::Units& u = s.units;
    const dem::ContactTable& c = s.system->config().contacts;
    const dem::ContactParams& gg = c.of(0, 0);
    EXPECT_NEAR(gg.kn * u.m_kg / (u.t0_s * u.t0_s), 1.309e4, 1e-6 * 1.309e4) << m.material;
    EXPECT_NEAR(c.wall.kn, gg.kn, 1e-9 * gg.kn) << m.material;
    EXPECT_NEAR(dem::restitution_of(gg.kn, gg.gamma_n, 0.5), m.e, 1e-9) << m.material << " grain-grain";
    EXPECT_NEAR(dem::restitution_of(c.wall.kn, c.wall.gamma_n, 1.0), m.e, 1e-9) << m.material << " grain-wall";
    // The steps per contact the scene asks for, not more: dt follows the material's stiffness.
    const double tc = dem::contact_time(gg.kn, gg.gamma_n, 0.5);
    EXPECT_LE(s.system->config().dt, tc / 8.0 * (1.0 + 1e-9)) << m.material;
  }
}

TEST(DemRigMaterials, TheWallsRestitutionAndFrictionAreTheirOwnKeys) {
  toml::table t = rig_scene("glass");
  dem::apply_override(t, "rig.grains=200");
  dem::apply_override(t, "contact.e_b=0.7");
  dem::apply_override(t, "contact.mu_w=0.1");
  const dem::DemScene s = dem::build_dem_scene(t, 1);
  const dem::ContactTable& c = s.system->config().contacts;
  EXPECT_NEAR(dem::restitution_of(c.of(0, 0).kn, c.of(0, 0).gamma_n, 0.5), 0.92, 1e-9);
  EXPECT_NEAR(dem::restitution_of(c.wall.kn, c.wall.gamma_n, 1.0), 0.7, 1e-9);
  EXPECT_DOUBLE_EQ(c.wall.mu, 0.1);
  EXPECT_DOUBLE_EQ(c.of(0, 0).mu, 0.5);
}

TEST(DemRigMaterials, AStiffnessInSiAndTheReducedKeysTogetherAreRefused) {
  toml::table t = rig_scene("steel");
  dem::apply_override(t, "contact.gamma_n=50");
  try {
    (void)dem::build_dem_scene(t, 1);
    FAIL() << "two ways of setting the contact must not both be taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("contact.gamma_n and contact.kn_n_per_m"), std::string::npos) << e.what();
  }
}

TEST(DemRigMaterials, GlassAndDelrinSettleUnderThePlateAndRunDriven) {
  for (const char* material : {"glass", "delrin"}) {
    toml::table t = rig_scene(material);
    dem::apply_override(t, "run.settle_time=0.3");
    dem::apply_override(t, "rig.motor_voltage_v=3");
    dem::apply_override(t, "drive.amplitude_m=5.3e-5");
    dem::apply_override(t, "drive.frequency_hz=137");  // 2 f1 at this A
    dem::DemScene s = dem::build_dem_scene(t, 1);
    dem::System& sys = *s.system;
    ASSERT_NO_THROW(dem::settle_and_start_drive(s)) << material;
    // The plate's weight (and the bed's) on the grains: the seed's 2600 grains under 218 g.
    EXPECT_LT(sys.snapshot().max_overlap, 0.01) << material << ": settled overlap";
    EXPECT_GT(sys.body(s.top).ref.z, sys.body(s.vane).ref.z + 3.0) << material << ": the plate rests on grains above the vane";
    const double theta0 = sys.body(s.vane).angle;
    ASSERT_NO_THROW(sys.run(static_cast<std::uint64_t>(s.units.time_from_si(0.05) / sys.config().dt))) << material;
    EXPECT_LT(sys.snapshot().max_overlap, sys.config().watchdogs.overlap_stop) << material;
    EXPECT_GT(sys.body(s.vane).angle, theta0) << material << ": the motor turns the vane forward";
  }
}
