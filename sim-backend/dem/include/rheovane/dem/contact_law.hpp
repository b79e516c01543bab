#pragma once
// The seed's linear spring-dashpot law (Silbert L2) as numbers: stiffness from the restitution
// coefficient (the seed's formula), contact time and natural frequency, and the per-pair-class
// parameter table the force kernel reads. Pure functions, no state.
#include <array>
#include <cstdint>
#include <string>

namespace rheovane::dem {

// e = exp[-pi / (2 sqrt(2 kn/(m gamma^2) - 1/4))], m the grain mass (so meff = m/2 for two grains).
// Inverse: kn = (pi^2 / (4 ln^2 e) + 1/4) m gamma^2 / 2. Throws std::invalid_argument for e outside (0,1)
// or gamma <= 0 (an elastic contact has no finite kn from e: give kn directly).
double kn_from_restitution(double e, double gamma_n, double grain_mass);
// The analytic e of a contact with effective mass meff (meff = m/2 grain-grain, m grain-wall).
double restitution_of(double kn, double gamma_n, double meff);
// Duration of an isolated contact, pi / sqrt(kn/meff - gamma^2/4); +inf when overdamped.
double contact_time(double kn, double gamma_n, double meff);
// Undamped natural frequency sqrt(kn/meff): velocity Verlet is stable for omega0*dt < 2.
double natural_frequency(double kn, double meff);

// Atom classes: a free grain, a grain of the driven bottom plate, a grain of a rigid body
// (probe, top plate, vane). Walls are separate (analytic surfaces).
enum class AtomClass : std::uint8_t { grain = 0, bottom = 1, body = 2 };
inline constexpr int kAtomClasses = 3;

struct ContactParams {
  double kn = 0.0;
  double kt = 0.0;
  double gamma_n = 0.0;
  double mu = 0.0;
  double mu_roll = 0.0;  // rolling resistance: a torque up to mu_roll R* |F_n| (R* the effective radius)
  bool boundary = false;  // dissipation here counts as "at the bottom" in the ledger
};

// Parameters for each ordered pair of atom classes, plus one row for grain-wall contacts.
struct ContactTable {
  std::array<ContactParams, kAtomClasses * kAtomClasses> pair{};
  ContactParams wall{};
  const ContactParams& of(int ci, int cj) const { return pair[ci * kAtomClasses + cj]; }
};

// Builds the table: kn_g for grain-grain and grain-body, kn_b for grain-bottom, kn_w for walls.
ContactTable make_contact_table(double kn_g, double kn_b, double kn_w, double kt_over_kn, double gamma_n,
                                double mu);

}  // namespace rheovane::dem
