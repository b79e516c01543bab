#include "rheovane/dem/contact_law.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace rheovane::dem {

double kn_from_restitution(double e, double gamma_n, double grain_mass) {
  if (!(e > 0.0 && e < 1.0)) {
    throw std::invalid_argument("restitution coefficient must be in (0, 1), got " + std::to_string(e) +
                                " (for an elastic contact set kn directly with gamma_n = 0)");
  }
  if (!(gamma_n > 0.0)) throw std::invalid_argument("gamma_n must be > 0 to derive kn from e");
  const double l = std::log(e);
  const double x = std::numbers::pi * std::numbers::pi / (4.0 * l * l);
  return (x + 0.25) * grain_mass * gamma_n * gamma_n / 2.0;
}

double restitution_of(double kn, double gamma_n, double meff) {
  const double w2 = kn / meff - gamma_n * gamma_n / 4.0;
  if (w2 <= 0.0) return 0.0;
  return std::exp(-gamma_n / 2.0 * std::numbers::pi / std::sqrt(w2));
}

double contact_time(double kn, double gamma_n, double meff) {
  const double w2 = kn / meff - gamma_n * gamma_n / 4.0;
  if (w2 <= 0.0) return std::numeric_limits<double>::infinity();
  return std::numbers::pi / std::sqrt(w2);
}

double natural_frequency(double kn, double meff) { return std::sqrt(kn / meff); }

ContactTable make_contact_table(double kn_g, double kn_b, double kn_w, double kt_over_kn, double gamma_n,
                                double mu) {
  ContactTable t;
  for (int i = 0; i < kAtomClasses; ++i) {
    for (int j = 0; j < kAtomClasses; ++j) {
      const bool bottom = (i == static_cast<int>(AtomClass::bottom)) || (j == static_cast<int>(AtomClass::bottom));
      const double kn = bottom ? kn_b : kn_g;
      t.pair[i * kAtomClasses + j] = {kn, kt_over_kn * kn, gamma_n, mu, 0.0, bottom};
    }
  }
  t.wall = {kn_w, kt_over_kn * kn_w, gamma_n, mu, 0.0, true};
  return t;
}

}  // namespace rheovane::dem
