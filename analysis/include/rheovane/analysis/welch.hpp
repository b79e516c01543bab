#pragma once
// Welch power spectral density with FFTW, matching scipy.signal.welch for the same parameters.
#include <cstddef>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "rheovane/analysis/series.hpp"

namespace rheovane::analysis {

enum class Window { hann, hamming, blackman, boxcar };
enum class Detrend { none, constant, linear };
enum class Scaling { density, spectrum };

struct WelchOptions {
  double fs = 1.0;
  std::size_t nperseg = 256;
  std::optional<std::size_t> noverlap;  // default nperseg / 2, as scipy
  Window window = Window::hann;
  Detrend detrend = Detrend::constant;
  Scaling scaling = Scaling::density;
};

struct Spectrum {
  std::vector<double> frequency_hz;
  std::vector<double> power;  // density: units^2/Hz; spectrum: units^2
  std::size_t segments = 0;
};

// Throws std::invalid_argument (naming the bad option) for fs <= 0, nperseg == 0,
// noverlap >= nperseg. Input shorter than nperseg uses nperseg = size, as scipy does.
Spectrum welch(std::span<const double> x, const WelchOptions& options);

// Welch over a Series: samples are taken as uniformly spaced at options.fs; a segment that holds
// a flagged or non-finite sample is skipped (not interpolated), so gaps never leak into the
// estimate. With all samples valid this equals welch(series.v, options).
Spectrum welch(const Series& x, const WelchOptions& options);

// The window scipy.signal.get_window(name, n) gives (periodic, "fftbins=True").
std::vector<double> make_window(Window w, std::size_t n);
std::string to_string(Window w);
std::string to_string(Detrend d);
std::string to_string(Scaling s);

Window parse_window(const std::string& name);      // "hann", "hamming", "blackman", "boxcar"
Detrend parse_detrend(const std::string& name);    // "none"/"false", "constant", "linear"
Scaling parse_scaling(const std::string& name);    // "density", "spectrum"

}  // namespace rheovane::analysis
