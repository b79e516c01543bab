#pragma once
// Spectral peaks at multiples of the drive frequency f and at the f/2 subharmonics that mark
// period doubling in the fluidized regime (seed, Fig. 3).
#include <cstddef>
#include <span>
#include <vector>

#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

namespace rheovane::analysis {

struct PeakPower {
  double frequency_hz = 0.0;
  double power = 0.0;         // integrated over the bins around the line
  double noise_floor = 0.0;   // median of the local neighbourhood
  double significance = 0.0;  // power / noise_floor
};

struct PeakReport {
  std::vector<PeakPower> harmonics;     // k f, k = 1..K below Nyquist
  std::vector<PeakPower> subharmonics;  // (k + 1/2) f
  double period_doubling_index = 0.0;   // sum subharmonic power / sum harmonic power
};

// Lines at k f (k = 1..max_harmonic) and at (k - 1/2) f, i.e. f/2, 3f/2, ... (the "(k + 1/2) f"
// of the seed with k from 0), each kept only when at or below the spectrum's last frequency.
// power = sum of the density over the 2h+1 bins around the line times the bin width (units^2
// for a density spectrum); noise_floor = median density of the bins h+1 .. halo away from the
// line and from the other lines, times the same 2h+1 bins' width, so significance ~ 1 for noise
// (a little above, as the median of a chi-square sits below its mean).
PeakReport find_drive_peaks(const Spectrum& s, double drive_hz, int max_harmonic = 4);

struct PeakOptions {
  std::size_t half_width_bins = 2;   // h: Hann's main lobe is +-2 bins
  std::size_t noise_halo_bins = 25;  // neighbourhood for the noise median
};
PeakReport find_drive_peaks(const Spectrum& s, double drive_hz, int max_harmonic, const PeakOptions& options);

// One line's power and significance; exclude_hz: other lines kept out of the noise median.
PeakPower measure_line(const Spectrum& s, double line_hz, const PeakOptions& options = {},
                       std::span<const double> exclude_hz = {});

// A point's regime from its Delta Z spectrum alone, as in the seed's Fig. 3: fluidized when the
// f/2 line stands out of the local noise (period doubling) and carries a noticeable share of
// the drive's power; frictional otherwise. (Regime::recovered needs the sweep: classify_point.)
struct SpectralClassOptions {
  double min_subharmonic_significance = 10.0;  // f/2 power over its local noise floor
  double min_period_doubling_index = 1e-3;     // sum subharmonic / sum harmonic power
};
Regime classify_spectrum(const PeakReport& r, const SpectralClassOptions& options = {});

}  // namespace rheovane::analysis
