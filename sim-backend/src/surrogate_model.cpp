#include "rheovane/sim/surrogate_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace rheovane::sim {

double default_f2_over_f1(const std::string& material) {
  // Seed: f2 ~ 3.5 f1 (steel), 5 f1 (glass). For delrin, f2/f1 = c / (1 - e^2) (the seed's
  // dissipation argument) calibrated on those two, with delrin's lower restitution (a polymer,
  // e ~ 0.7 against ~0.8 for steel) gives about 2.5.
  if (material == "glass") return 5.0;
  if (material == "delrin") return 2.5;
  return 3.5;
}

SurrogateParams surrogate_params_from(const Scene& scene) {
  const toml::table& t = scene.table;
  SurrogateParams p;
  p.f2_over_f1 = default_f2_over_f1(scene.material.name);
  p.g = scene_number(t, "surrogate.g", p.g, 0.1, 100.0);
  p.b_rad_s_per_mm = scene_number(t, "surrogate.b_rad_s_per_mm", p.b_rad_s_per_mm, 0.0, 1000.0);
  p.f2_over_f1 = scene_number(t, "surrogate.f2_over_f1", p.f2_over_f1, 1.6, 100.0);
  p.rise_width = scene_number(t, "surrogate.rise_width", p.rise_width, 1e-3, 10.0);
  p.fall_knee = scene_number(t, "surrogate.fall_knee", p.fall_knee, 1.0, p.f2_over_f1 - 0.05);
  p.fall_exponent = scene_number(t, "surrogate.fall_exponent", p.fall_exponent, 0.5, 50.0);
  p.omega_noise_rel = scene_number(t, "surrogate.omega_noise_rel", p.omega_noise_rel, 0.0, 2.0);
  p.omega_noise_tau_s = scene_number(t, "surrogate.omega_noise_tau_s", p.omega_noise_tau_s, 1e-4, 100.0);
  p.omega_relax_tau_s = scene_number(t, "surrogate.omega_relax_tau_s", p.omega_relax_tau_s, 1e-4, 100.0);
  p.dz_subharmonic = scene_number(t, "surrogate.dz_subharmonic", p.dz_subharmonic, 0.0, 100.0);
  p.dz_dilation_m = scene_number(t, "surrogate.dz_dilation_m", p.dz_dilation_m, 0.0, 1e-2);

  p.encoder_counts_per_rev = scene_number(t, "sensors.encoder_counts_per_rev", p.encoder_counts_per_rev, 4, 1 << 30);
  p.encoder_rate_hz = scene_number(t, "sensors.encoder_rate_hz", p.encoder_rate_hz, 1, 100000);
  p.laser_rate_hz = scene_number(t, "sensors.laser_rate_hz", p.laser_rate_hz, 1, 100000);
  p.laser_noise_m = scene_number(t, "sensors.laser_noise_m", p.laser_noise_m, 0, 1e-3);
  p.invalid_angle_probability = scene_number(t, "faults.invalid_angle_probability", 0.0, 0.0, 1.0);
  p.invalid_laser_probability = scene_number(t, "faults.invalid_laser_probability", 0.0, 0.0, 1.0);

  p.angle_noise = scene_flag(t, "effects.angle_noise", p.angle_noise);
  p.quantisation = scene_flag(t, "effects.quantisation", p.quantisation);
  p.subharmonics = scene_flag(t, "effects.subharmonics", p.subharmonics);
  p.laser_noise = scene_flag(t, "effects.laser_noise", p.laser_noise);

  p.max_amplitude_m = scene_number(t, "shaker.max_amplitude_mm", p.max_amplitude_m * 1e3, 1e-4, 10.0) * 1e-3;
  p.max_frequency_hz = scene_number(t, "shaker.max_frequency_hz", p.max_frequency_hz, 1.0, 1e5);
  return p;
}

double onset_frequency_hz(double amplitude_m, double g) {
  if (amplitude_m <= 0.0) return std::numeric_limits<double>::infinity();
  return std::sqrt(g / amplitude_m) / (2.0 * std::numbers::pi);
}

double fluidity(const SurrogateParams& p, double frequency_hz, double amplitude_m) {
  if (frequency_hz <= 0.0 || amplitude_m <= 0.0) return 0.0;
  const double x = frequency_hz / onset_frequency_hz(amplitude_m, p.g);
  if (x <= 1.0) return 0.0;
  const double rise = 1.0 - std::exp(-(x - 1.0) / p.rise_width);
  double fall = 1.0;
  if (x > p.fall_knee) {
    const double u = (x - p.fall_knee) / (p.f2_over_f1 - p.fall_knee);
    fall = 1.0 / (1.0 + std::pow(u, p.fall_exponent));
  }
  return rise * fall;
}

double steady_omega(const SurrogateParams& p, double frequency_hz, double amplitude_m, double motor_v) {
  if (motor_v < p.stiction_motor_v) return 0.0;
  const double omega_max = p.b_rad_s_per_mm * amplitude_m * 1e3;
  return omega_max * fluidity(p, frequency_hz, amplitude_m) * (motor_v / p.nominal_motor_v);
}

}  // namespace rheovane::sim
