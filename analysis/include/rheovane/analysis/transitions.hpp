#pragma once
// The sweep's transitions from omega(f): fluidization onset f1, the maximum, and the
// viscosity-recovery frequency f2 where omega falls to a fraction of omega_max.
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace rheovane::analysis {

struct SweepPoint {
  double frequency_hz = 0.0;
  double omega = 0.0;
  double omega_err = 0.0;
};

struct TransitionOptions {
  double onset_fraction = 0.1;     // f1: first upward crossing of this fraction of omega_max
  double recovery_fraction = 0.5;  // f2: first downward crossing after f_max (0.25: seed's sims)
  double min_significance = 3.0;   // omega_max must exceed this many errors to count as motion
};

struct Transitions {
  bool moving = false;  // false: flat curve, no transition reported
  double omega_max = 0.0;
  double omega_max_err = 0.0;
  std::optional<double> f1_hz, f1_err_hz;
  std::optional<double> f_max_hz;
  std::optional<double> f2_hz, f2_err_hz;
  std::string note;  // why something is missing
};

// Points need not be sorted; they are sorted by frequency (repeats at one f are averaged).
Transitions detect_transitions(std::span<const SweepPoint> points, const TransitionOptions& options = {});

// 2 pi f1 = sqrt(g / A) (Capozza et al.; seed Eq. 2).
double theory_f1_hz(double amplitude_m, double g = 9.81);
// Capozza's f2 = sqrt(2 pi) f1.
double capozza_f2_hz(double amplitude_m, double g = 9.81);

enum class Regime { frictional, fluidized, recovered };
std::string to_string(Regime r);
Regime classify_point(double frequency_hz, double omega, const Transitions& t);

}  // namespace rheovane::analysis
