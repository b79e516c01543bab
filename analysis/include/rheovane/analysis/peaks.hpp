#pragma once
// Spectral peaks at multiples of the drive frequency f and at the f/2 subharmonics that mark
// period doubling in the fluidized regime (seed, Fig. 3).
#include <vector>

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

PeakReport find_drive_peaks(const Spectrum& s, double drive_hz, int max_harmonic = 4);

}  // namespace rheovane::analysis
