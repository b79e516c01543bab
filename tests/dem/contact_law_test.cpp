// The seed's e(kn, gamma_n) formula, its inverse, and the contact times of physics-dem.md.
#include <gtest/gtest.h>

#include "rheovane/dem/contact_law.hpp"

using namespace rheovane::dem;

TEST(ContactLaw, RestitutionMatchesTheSeedFormulaForTheReferenceStiffness) {
  // physics-dem.md: kn = 2e5, gamma_n = 50, m = 1 -> e = 0.88313, t_c = 4.971e-3 (grain-grain).
  EXPECT_NEAR(restitution_of(2e5, 50.0, 0.5), 0.88313, 5e-5);
  EXPECT_NEAR(contact_time(2e5, 50.0, 0.5), 4.971e-3, 2e-6);
  EXPECT_NEAR(restitution_of(2e4, 50.0, 0.5), 0.67314, 5e-5);
  // Grain-wall (meff = m): 0.8387, t_c = 7.04e-3.
  EXPECT_NEAR(restitution_of(2e5, 50.0, 1.0), 0.8387, 1e-4);
  EXPECT_NEAR(contact_time(2e5, 50.0, 1.0), 7.04e-3, 1e-5);
}

TEST(ContactLaw, StiffnessFromRestitutionInvertsTheFormula) {
  for (double e : {0.5, 0.75, 0.88313, 0.95, 0.99}) {
    const double kn = kn_from_restitution(e, 50.0, 1.0);
    EXPECT_NEAR(restitution_of(kn, 50.0, 0.5), e, 1e-12) << e;
  }
  EXPECT_NEAR(kn_from_restitution(0.88313, 50.0, 1.0), 2e5, 50.0);
}

TEST(ContactLaw, RefusesRestitutionWithoutFiniteStiffness) {
  EXPECT_THROW(kn_from_restitution(1.0, 50.0, 1.0), std::invalid_argument);
  EXPECT_THROW(kn_from_restitution(0.0, 50.0, 1.0), std::invalid_argument);
  EXPECT_THROW(kn_from_restitution(0.9, 0.0, 1.0), std::invalid_argument);
}

TEST(ContactLaw, TableUsesBottomStiffnessOnlyForGrainBottomPairs) {
  const ContactTable t = make_contact_table(1.0, 2.0, 3.0, 2.0 / 7.0, 50.0, 0.5);
  EXPECT_EQ(t.of(0, 0).kn, 1.0);
  EXPECT_EQ(t.of(0, 1).kn, 2.0);
  EXPECT_EQ(t.of(1, 0).kn, 2.0);
  EXPECT_EQ(t.of(0, 2).kn, 1.0);
  EXPECT_EQ(t.wall.kn, 3.0);
  EXPECT_NEAR(t.of(0, 0).kt, 2.0 / 7.0, 1e-15);
  EXPECT_TRUE(t.of(0, 1).boundary);
  EXPECT_FALSE(t.of(0, 2).boundary);
}
