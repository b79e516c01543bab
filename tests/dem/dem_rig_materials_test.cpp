// The rig scenes for the seed's three materials: every material's contact stiffness is its own
// (Hertz at the bed's and the plate's load, up to the scene's cap), each with its own restitution;
// and glass and delrin, which steel's reduced-unit stiffness left refused while settling, settle
// under the 218 g plate with overlaps below 1 % of d and run driven with the motor on.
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
  double e, young_pa, poisson, mass_kg;
};
constexpr Expected kMaterials[] = {{"steel", 0.8831, 200e9, 0.29, 0.267e-3},
                                   {"glass", 0.92, 63e9, 0.22, 0.0854e-3},
                                   {"delrin", 0.85, 2.9e9, 0.35, 0.0462e-3}};

// Hertz, linearised at the mean load per grain of the floor's layer, for 2600 grains of 4 mm under
// the 218 g plate in the 90 mm cylinder: 0.8 of a hexagonal layer's grains.
double hertz_kn(const Expected& m) {
  const double radius_d = 0.045 / 0.004;
  const double per_layer = 0.8 * 3.141592653589793 * radius_d * radius_d / (std::sqrt(3.0) / 2.0);
  const double load = (2600.0 * m.mass_kg + 0.218) * 9.81 / per_layer;
  const double e_star = m.young_pa / (2.0 * (1.0 - m.poisson * m.poisson));
  return std::cbrt(6.0 * e_star * e_star * 0.001 * load);
}

}  // namespace

TEST(DemRigMaterials, EveryMaterialHasItsOwnStiffnessAndRestitution) {
  for (const Expected& m : kMaterials) {
    toml::table t = rig_scene(m.material);
    const dem::DemScene s = dem::build_dem_scene(t, 1);  // finalize() checks dt against every contact
    const dem::Units& u = s.units;
    const dem::ContactTable& c = s.system->config().contacts;
    const dem::ContactParams& gg = c.of(0, 0);
    // Steel (1.2e6 N/m) and glass (4.3e5) are capped at the scene's 2.1e5 N/m, delrin (5.3e4) is not.
    const double kn_si = std::min(2.1e5, hertz_kn(m));
    EXPECT_NEAR(gg.kn * u.m_kg / (u.t0_s * u.t0_s), kn_si, 1e-6 * kn_si) << m.material;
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

// contact.mu_roll turns the rolling resistance on at every contact (contact.mu_roll_w, the walls'
// own, follows it unless given); without it the scene runs the seed's model, the effect off.
TEST(DemRigMaterials, TheRollingResistanceIsAnEffectItsKeysTurnOn) {
  toml::table t = rig_scene("steel");
  dem::apply_override(t, "rig.grains=200");
  {
    const dem::DemScene s = dem::build_dem_scene(t, 1);
    EXPECT_FALSE(s.system->config().effects.rolling);
    EXPECT_DOUBLE_EQ(s.system->config().contacts.of(0, 0).mu_roll, 0.0);
  }
  dem::apply_override(t, "contact.mu_roll=0.05");
  {
    const dem::DemScene s = dem::build_dem_scene(t, 1);
    const dem::ContactTable& c = s.system->config().contacts;
    EXPECT_TRUE(s.system->config().effects.rolling);
    for (int i = 0; i < dem::kAtomClasses; ++i) {
      for (int j = 0; j < dem::kAtomClasses; ++j) EXPECT_DOUBLE_EQ(c.of(i, j).mu_roll, 0.05);
    }
    EXPECT_DOUBLE_EQ(c.wall.mu_roll, 0.05);
  }
  dem::apply_override(t, "contact.mu_roll_w=0.01");
  EXPECT_DOUBLE_EQ(dem::build_dem_scene(t, 1).system->config().contacts.wall.mu_roll, 0.01);
}

TEST(DemRigMaterials, ARollingResistanceWithoutSpinsIsRefusedWithTheKeysToChange) {
  toml::table t = rig_scene("steel");
  dem::apply_override(t, "rig.grains=200");
  dem::apply_override(t, "contact.mu_roll=0.05");
  dem::apply_override(t, "effects.rotations=false");
  try {
    (void)dem::build_dem_scene(t, 1);
    FAIL() << "a rolling resistance needs the grains' spins";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("contact.mu_roll = 0.05"), std::string::npos) << what;
    EXPECT_NE(what.find("effects.rotations = true"), std::string::npos) << what;
  }
}

TEST(DemRigMaterials, AStiffnessInSiAndTheReducedKeysTogetherAreRefused) {
  toml::table t = rig_scene("steel");
  dem::apply_override(t, "contact.kn_n_per_m=1e5");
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
    dem::apply_override(t, "run.settle_time=0.2");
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
    ASSERT_NO_THROW(sys.run(static_cast<std::uint64_t>(s.units.time_from_si(0.02) / sys.config().dt))) << material;
    EXPECT_LT(sys.snapshot().max_overlap, sys.config().watchdogs.overlap_stop) << material;
    EXPECT_GT(sys.body(s.vane).angle, theta0) << material << ": the motor turns the vane forward";
  }
}
