#pragma once
// Small builders shared by the DEM tests: a system with given contacts and no periodicity.
#include "rheovane/dem/system.hpp"

namespace rheovane::dem::test {

inline SystemConfig isolated_config(double kn, double gamma_n, double dt, double mu = 0.5) {
  SystemConfig c;
  c.dt = dt;
  c.gravity = {0.0, 0.0, 0.0};
  c.contacts = make_contact_table(kn, kn, kn, 2.0 / 7.0, gamma_n, mu);
  c.min_steps_per_contact = 1.0;
  return c;
}

}  // namespace rheovane::dem::test
