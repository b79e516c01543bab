#pragma once
// The sweep's transitions from omega(f): fluidization onset f1, the maximum, and the
// viscosity-recovery frequency f2 where omega falls to a fraction of omega_max.
#include <cstddef>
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
  // Added detail:
  std::optional<double> f_max_err_hz;  // half the spacing to the neighbouring frequencies
  double onset_omega = 0.0;            // onset_fraction * omega_max (the f1 threshold)
  double recovery_omega = 0.0;         // recovery_fraction * omega_max (the f2 threshold)
  std::size_t frequencies = 0;         // distinct frequencies after merging repeats
  std::size_t bootstrap_resamples = 0; // 0: no repeats and no errors, bracket error only
};

// Points need not be sorted; they are sorted by frequency (repeats at one f are averaged; the
// error of a merged point is max(standard error of the repeats, combined stated errors)).
// omega_max must be > 0 and some point must stand > min_significance x its error above zero,
// otherwise moving = false. Without any stated error or repeat, the error is the curve's own
// point-to-point scatter (median absolute step / (0.6745 sqrt 2), from 5 points on), so noise
// alone never makes a transition.
// omega_max (the thresholds' reference): where 4 or more contiguous points around the largest
// one are above 80 % of it and a weighted quadratic describes them within their errors, the
// fit's largest value there (its error the bootstrap spread), so a finely sampled plateau's
// luckiest point does not set it; otherwise (or at an end of the sweep) the largest point.
// f1: the upward crossing of onset_fraction * omega_max that leads to the maximum (between the
// last point below the threshold before f_max and the next one), linearly interpolated; on a
// clean curve this is the first upward crossing, while an isolated noisy point at low f cannot
// fake an early onset. Absent when omega is above the threshold from the first frequency on.
// f2: first downward crossing of recovery_fraction * omega_max after f_max, interpolated;
// absent when the curve never drops. Errors: half the bracket spacing, combined in quadrature
// with the spread of a bootstrap: every merged point varied by its error (repeats without any
// error resampled).
Transitions detect_transitions(std::span<const SweepPoint> points, const TransitionOptions& options = {});

// 2 pi f1 = sqrt(g / A) (Capozza et al.; seed Eq. 2).
double theory_f1_hz(double amplitude_m, double g = 9.81);
// Capozza's f2 = sqrt(2 pi) f1.
double capozza_f2_hz(double amplitude_m, double g = 9.81);

enum class Regime { frictional, fluidized, recovered };
std::string to_string(Regime r);
// frictional: no motion in the sweep, below f1 (or f1 unknown), or stalled (omega below the
// onset threshold) before f2; recovered: at or above f2; fluidized otherwise.
Regime classify_point(double frequency_hz, double omega, const Transitions& t);

}  // namespace rheovane::analysis
