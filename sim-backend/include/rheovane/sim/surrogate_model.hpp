#pragma once
// The cheap surrogate of the rig: closed-form phenomenology of the seed instead of grains.
// omega(f, A) is 0 below f1 = sqrt(g/A)/2pi, rises to omega_max = b A, and falls to half of it
// near f2 = r2 f1 (material dependent). Delta Z carries harmonics of f in every regime and f/2
// subharmonics (period doubling) in the fluidized band. Pure functions of the parameters.
#include <string>

#include <toml++/toml.h>

#include "rheovane/sim/scene.hpp"

namespace rheovane::sim {

struct SurrogateParams {
  double g = 9.81;
  double b_rad_s_per_mm = 4.66;   // omega_max = b A (seed, steel)
  double f2_over_f1 = 3.5;        // steel 3.5, glass 5 (seed); delrin 2.5 (see docs/ARCHITECTURE.md)
  double rise_width = 0.15;       // width of the onset, in units of f/f1
  double fall_knee = 1.5;         // f/f1 where the recovery starts
  double fall_exponent = 4.0;
  double nominal_motor_v = 3.0;   // the seed's motor voltage (tau ~ 6e-3 N m)
  double stiction_motor_v = 0.5;  // below this the vane does not move even when fluidized
  double omega_noise_rel = 0.08;  // relative std of the vane's velocity fluctuations
  double omega_noise_tau_s = 0.1; // their correlation time
  double omega_relax_tau_s = 0.3; // how fast omega follows a new (f, A): why the sweep settles
  double motor_resistance_ohm = 20.0;

  // Delta Z (top plate, laser frame), in units of A unless stated.
  double dz_harmonic2 = 0.15;
  double dz_harmonic3 = 0.05;
  double dz_subharmonic = 0.6;      // (1/2) f line at full fluidization
  double dz_subharmonic3 = 0.2;     // (3/2) f line
  double dz_dilation_m = 80e-6;     // mean lift of the plate when fully fluidized
  double dz_phase_flip_rate_hz = 0.5;

  // Sensors.
  double encoder_counts_per_rev = 4096;
  double encoder_rate_hz = 200;
  double laser_rate_hz = 1500;
  double laser_range_m = 10e-3;
  double laser_bits = 14;
  double laser_noise_m = 0.3e-6;
  double laser_offset_m = 5e-3;     // plate rest position within the measuring range
  double invalid_angle_probability = 0.0;  // fault injection: flagged encoder samples
  double invalid_laser_probability = 0.0;

  // Effects a scene can switch off (the surrogate simulates only what is asked for).
  bool angle_noise = true;
  bool quantisation = true;
  bool subharmonics = true;
  bool laser_noise = true;

  // Shaker limits of the virtual instrument.
  double max_amplitude_m = 0.2e-3;
  double min_frequency_hz = 1.0;
  double max_frequency_hz = 2000.0;
};

// Reads [surrogate], [sensors], [effects], [shaker] over the material's defaults.
SurrogateParams surrogate_params_from(const Scene& scene);
double default_f2_over_f1(const std::string& material);

// Fluidization onset frequency 2 pi f1 = sqrt(g/A).
double onset_frequency_hz(double amplitude_m, double g);
// Fraction of omega_max (0..1) reached at (f, A): rise above f1 times recovery fall.
double fluidity(const SurrogateParams& p, double frequency_hz, double amplitude_m);
// Steady-state vane velocity for (f, A, motor voltage).
double steady_omega(const SurrogateParams& p, double frequency_hz, double amplitude_m, double motor_v);

}  // namespace rheovane::sim
