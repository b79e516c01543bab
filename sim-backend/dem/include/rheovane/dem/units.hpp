#pragma once
// Reduced units (d, m, t0) of the DEM and the one conversion to SI at the rig boundary.
// The seed's choice g = 10 d/t0^2 fixes t0 = sqrt(10 d / g_SI) once d is known.
#include <cmath>

namespace rheovane::dem {

struct Units {
  double d_m = 1.0;    // grain diameter, metres
  double m_kg = 1.0;   // grain mass, kilograms
  double t0_s = 1.0;   // time unit, seconds

  // Units in which gravity reads g_reduced d/t0^2 (the seed: 10).
  static Units from_grain(double d_m, double m_kg, double g_reduced = 10.0, double g_si = 9.81) {
    return {d_m, m_kg, std::sqrt(g_reduced * d_m / g_si)};
  }
  double length_to_si(double l) const { return l * d_m; }
  double length_from_si(double l) const { return l / d_m; }
  double time_to_si(double t) const { return t * t0_s; }
  double time_from_si(double t) const { return t / t0_s; }
  double frequency_from_si(double f) const { return f * t0_s; }
  double frequency_to_si(double f) const { return f / t0_s; }
  double mass_from_si(double m) const { return m / m_kg; }
  double torque_from_si(double tau) const { return tau * t0_s * t0_s / (m_kg * d_m * d_m); }
  double torque_to_si(double tau) const { return tau * m_kg * d_m * d_m / (t0_s * t0_s); }
  double inertia_from_si(double i) const { return i / (m_kg * d_m * d_m); }
  double angular_velocity_to_si(double w) const { return w / t0_s; }
};

}  // namespace rheovane::dem
