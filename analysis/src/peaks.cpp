#include "rheovane/analysis/peaks.hpp"

#include <algorithm>
#include <cmath>

namespace rheovane::analysis {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  double m = *mid;
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), mid));
  return m;
}

}  // namespace

PeakPower measure_line(const Spectrum& s, double line_hz, const PeakOptions& o, std::span<const double> exclude_hz) {
  PeakPower p;
  p.frequency_hz = line_hz;
  const std::size_t nb = s.power.size();
  if (nb < 2 || s.frequency_hz.size() != nb) return p;
  const double df = s.frequency_hz[1] - s.frequency_hz[0];
  if (!(df > 0.0)) return p;
  const auto centre = static_cast<long>(std::lround(line_hz / df));
  const long last = static_cast<long>(nb) - 1;
  if (centre < 0 || centre > last) return p;
  const long h = static_cast<long>(o.half_width_bins);
  double sum = 0.0;
  long count = 0;
  for (long k = std::max(0L, centre - h); k <= std::min(last, centre + h); ++k) {
    if (std::isfinite(s.power[static_cast<std::size_t>(k)])) sum += s.power[static_cast<std::size_t>(k)];
    ++count;
  }
  p.power = sum * df;

  // Local noise: bins between the line's guard and the halo, away from other lines.
  const long guard = h + 1;
  const long halo = std::max<long>(static_cast<long>(o.noise_halo_bins), guard + 4);
  std::vector<double> noise;
  for (long k = std::max(0L, centre - halo); k <= std::min(last, centre + halo); ++k) {
    if (std::labs(k - centre) < guard || k == 0) continue;
    bool near_other = false;
    for (double f : exclude_hz) {
      const long c2 = static_cast<long>(std::lround(f / df));
      if (c2 != centre && std::labs(k - c2) < guard) near_other = true;
    }
    const double v = s.power[static_cast<std::size_t>(k)];
    if (!near_other && std::isfinite(v)) noise.push_back(v);
  }
  p.noise_floor = median(std::move(noise)) * static_cast<double>(count) * df;
  p.significance = p.noise_floor > 0.0 ? p.power / p.noise_floor : (p.power > 0.0 ? INFINITY : 0.0);
  return p;
}

PeakReport find_drive_peaks(const Spectrum& s, double drive_hz, int max_harmonic) {
  return find_drive_peaks(s, drive_hz, max_harmonic, PeakOptions{});
}

PeakReport find_drive_peaks(const Spectrum& s, double drive_hz, int max_harmonic, const PeakOptions& o) {
  PeakReport r;
  if (!(drive_hz > 0.0) || s.frequency_hz.size() < 2 || max_harmonic < 1) return r;
  const double nyquist = s.frequency_hz.back();
  std::vector<double> lines;
  for (int k = 1; k <= max_harmonic; ++k) {
    lines.push_back(k * drive_hz);
    lines.push_back((k - 0.5) * drive_hz);
  }
  double harm = 0.0, sub = 0.0;
  for (int k = 1; k <= max_harmonic; ++k) {
    const double fh = k * drive_hz, fs = (k - 0.5) * drive_hz;
    if (fs <= nyquist) {
      r.subharmonics.push_back(measure_line(s, fs, o, lines));
      sub += r.subharmonics.back().power;
    }
    if (fh <= nyquist) {
      r.harmonics.push_back(measure_line(s, fh, o, lines));
      harm += r.harmonics.back().power;
    }
  }
  r.period_doubling_index = harm > 0.0 ? sub / harm : 0.0;
  return r;
}

Regime classify_spectrum(const PeakReport& r, const SpectralClassOptions& o) {
  if (r.subharmonics.empty()) return Regime::frictional;
  const PeakPower& half = r.subharmonics.front();
  if (half.significance >= o.min_subharmonic_significance && r.period_doubling_index >= o.min_period_doubling_index)
    return Regime::fluidized;
  return Regime::frictional;
}

}  // namespace rheovane::analysis
