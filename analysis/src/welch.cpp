#include "rheovane/analysis/welch.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <numbers>
#include <unordered_map>

#include "fft.hpp"

namespace rheovane::analysis {
namespace detail {
namespace {

class PlanCache {
 public:
  static PlanCache& instance() {
    static PlanCache c;
    return c;
  }
  fftw_plan get(std::size_t n) {
    std::lock_guard lock(mutex_);
    auto it = plans_.find(n);
    if (it != plans_.end()) return it->second;
    double* in = fftw_alloc_real(n);
    fftw_complex* out = fftw_alloc_complex(n / 2 + 1);
    fftw_plan p = fftw_plan_dft_r2c_1d(static_cast<int>(n), in, out, FFTW_ESTIMATE);
    fftw_free(in);
    fftw_free(out);
    if (p == nullptr) throw std::runtime_error("FFTW could not plan a real FFT of length " + std::to_string(n));
    plans_.emplace(n, p);
    return p;
  }
  std::size_t size() {
    std::lock_guard lock(mutex_);
    return plans_.size();
  }
  // FFTW documents only fftw_execute (and its new-array variants) as thread-safe, so every other
  // FFTW call here, allocation included, goes through this one mutex.
  std::mutex& mutex() { return mutex_; }
  ~PlanCache() {
    std::lock_guard lock(mutex_);
    for (auto& [n, p] : plans_) fftw_destroy_plan(p);
  }

 private:
  PlanCache() = default;
  std::mutex mutex_;
  std::unordered_map<std::size_t, fftw_plan> plans_;
};

}  // namespace

R2C::R2C(std::size_t n) : n_(n) {
  auto& cache = PlanCache::instance();
  plan_ = cache.get(n);
  std::lock_guard lock(cache.mutex());
  in_ = fftw_alloc_real(n);
  out_ = reinterpret_cast<double*>(fftw_alloc_complex(n / 2 + 1));
  if (in_ == nullptr || out_ == nullptr) {
    fftw_free(in_);
    fftw_free(out_);
    throw std::bad_alloc();
  }
}

R2C::~R2C() {
  std::lock_guard lock(PlanCache::instance().mutex());
  fftw_free(in_);
  fftw_free(out_);
}

const double* R2C::execute() {
  fftw_execute_dft_r2c(static_cast<fftw_plan>(plan_), in_, reinterpret_cast<fftw_complex*>(out_));
  return out_;
}

std::size_t plan_cache_size() { return PlanCache::instance().size(); }

SegmentProcessor::SegmentProcessor(std::size_t n, int win, int det, int scal, double fs_)
    : nperseg(n), detrend(det), window(make_window(static_cast<Window>(win), n)), fft(n) {
  double s1 = 0.0, s2 = 0.0;
  for (double w : window) {
    s1 += w;
    s2 += w * w;
  }
  scale = static_cast<Scaling>(scal) == Scaling::density ? 1.0 / (fs_ * s2) : 1.0 / (s1 * s1);
}

void SegmentProcessor::add_segment(const double* x, std::vector<double>& acc) {
  const std::size_t n = nperseg;
  double* in = fft.input();
  std::copy(x, x + n, in);
  const auto det = static_cast<Detrend>(detrend);
  if (det == Detrend::constant) {
    double m = 0.0;
    for (std::size_t i = 0; i < n; ++i) m += in[i];
    m /= static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) in[i] -= m;
  } else if (det == Detrend::linear) {
    const double c = 0.5 * static_cast<double>(n - 1);
    double m = 0.0;
    for (std::size_t i = 0; i < n; ++i) m += in[i];
    m /= static_cast<double>(n);
    double sxx = 0.0, sxy = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = static_cast<double>(i) - c;
      sxx += dx * dx;
      sxy += dx * (in[i] - m);
    }
    const double b = sxx > 0.0 ? sxy / sxx : 0.0;
    for (std::size_t i = 0; i < n; ++i) in[i] -= m + b * (static_cast<double>(i) - c);
  }
  for (std::size_t i = 0; i < n; ++i) in[i] *= window[i];
  const double* X = fft.execute();
  const std::size_t nb = n / 2 + 1;
  if (acc.size() != nb) acc.assign(nb, 0.0);
  for (std::size_t k = 0; k < nb; ++k) {
    const double re = X[2 * k], im = X[2 * k + 1];
    double p = (re * re + im * im) * scale;
    const bool unpaired = k == 0 || (n % 2 == 0 && k == nb - 1);
    if (!unpaired) p *= 2.0;
    acc[k] += p;
  }
}

}  // namespace detail

std::vector<double> make_window(Window w, std::size_t n) {
  std::vector<double> out(n, 1.0);
  if (n <= 1 || w == Window::boxcar) return out;
  std::vector<double> a;
  switch (w) {
    case Window::hann: a = {0.5, 0.5}; break;
    case Window::hamming: a = {0.54, 0.46}; break;
    case Window::blackman: a = {0.42, 0.50, 0.08}; break;
    case Window::boxcar: break;
  }
  // As scipy's general_cosine with sym=False: n + 1 symmetric points on [-pi, pi], truncated.
  const double step = 2.0 * std::numbers::pi / static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double fac = -std::numbers::pi + static_cast<double>(i) * step;
    double v = 0.0;
    for (std::size_t k = 0; k < a.size(); ++k) v += a[k] * std::cos(static_cast<double>(k) * fac);
    out[i] = v;
  }
  return out;
}

namespace {

struct Resolved {
  std::size_t nperseg, noverlap, step;
};

Resolved resolve(std::size_t length, const WelchOptions& o) {
  if (!(o.fs > 0.0) || !std::isfinite(o.fs)) throw std::invalid_argument("welch: fs must be > 0");
  if (o.nperseg == 0) throw std::invalid_argument("welch: nperseg must be > 0");
  if (o.noverlap && *o.noverlap >= o.nperseg)
    throw std::invalid_argument("welch: noverlap must be less than nperseg");
  Resolved r{};
  r.nperseg = std::min(o.nperseg, length);
  r.noverlap = o.noverlap ? *o.noverlap : r.nperseg / 2;
  if (length > 0 && r.noverlap >= r.nperseg)
    throw std::invalid_argument("welch: noverlap must be less than nperseg (input shorter than nperseg)");
  r.step = r.nperseg - r.noverlap;
  return r;
}

Spectrum finish(std::vector<double> acc, std::size_t segments, std::size_t nperseg, double fs) {
  Spectrum s;
  s.segments = segments;
  const std::size_t nb = nperseg / 2 + 1;
  s.frequency_hz.resize(nb);
  for (std::size_t k = 0; k < nb; ++k) s.frequency_hz[k] = static_cast<double>(k) * fs / static_cast<double>(nperseg);
  if (segments == 0) {
    s.power.assign(nb, std::numeric_limits<double>::quiet_NaN());
    return s;
  }
  for (auto& p : acc) p /= static_cast<double>(segments);
  s.power = std::move(acc);
  return s;
}

}  // namespace

Spectrum welch(std::span<const double> x, const WelchOptions& options) {
  const Resolved r = resolve(x.size(), options);
  if (x.empty()) return {};
  detail::SegmentProcessor proc(r.nperseg, static_cast<int>(options.window), static_cast<int>(options.detrend),
                                static_cast<int>(options.scaling), options.fs);
  std::vector<double> acc(r.nperseg / 2 + 1, 0.0);
  std::size_t segs = 0;
  for (std::size_t s0 = 0; s0 + r.nperseg <= x.size(); s0 += r.step) {
    proc.add_segment(x.data() + s0, acc);
    ++segs;
  }
  return finish(std::move(acc), segs, r.nperseg, options.fs);
}

Spectrum welch(const Series& x, const WelchOptions& options) {
  const std::size_t n = x.v.size();
  const Resolved r = resolve(n, options);
  if (n == 0) return {};
  // Prefix count of bad samples, so each segment is checked in O(1).
  std::vector<std::size_t> bad(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const bool ok = (x.valid.empty() || (i < x.valid.size() && x.valid[i] != 0)) && std::isfinite(x.v[i]);
    bad[i + 1] = bad[i] + (ok ? 0 : 1);
  }
  detail::SegmentProcessor proc(r.nperseg, static_cast<int>(options.window), static_cast<int>(options.detrend),
                                static_cast<int>(options.scaling), options.fs);
  std::vector<double> acc(r.nperseg / 2 + 1, 0.0);
  std::size_t segs = 0;
  for (std::size_t s0 = 0; s0 + r.nperseg <= n; s0 += r.step) {
    if (bad[s0 + r.nperseg] != bad[s0]) continue;
    proc.add_segment(x.v.data() + s0, acc);
    ++segs;
  }
  return finish(std::move(acc), segs, r.nperseg, options.fs);
}

namespace {
std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

Window parse_window(const std::string& name) {
  const auto s = lower(name);
  if (s == "hann" || s == "han" || s == "hanning") return Window::hann;
  if (s == "hamming" || s == "hamm" || s == "ham") return Window::hamming;
  if (s == "blackman" || s == "black" || s == "blk") return Window::blackman;
  if (s == "boxcar" || s == "box" || s == "ones" || s == "rect" || s == "rectangular") return Window::boxcar;
  throw std::invalid_argument("window: unknown window '" + name + "' (hann, hamming, blackman, boxcar)");
}

Detrend parse_detrend(const std::string& name) {
  const auto s = lower(name);
  if (s == "none" || s == "false") return Detrend::none;
  if (s == "constant") return Detrend::constant;
  if (s == "linear") return Detrend::linear;
  throw std::invalid_argument("detrend: unknown detrend '" + name + "' (none, constant, linear)");
}

Scaling parse_scaling(const std::string& name) {
  const auto s = lower(name);
  if (s == "density") return Scaling::density;
  if (s == "spectrum") return Scaling::spectrum;
  throw std::invalid_argument("scaling: unknown scaling '" + name + "' (density, spectrum)");
}

std::string to_string(Window w) {
  switch (w) {
    case Window::hann: return "hann";
    case Window::hamming: return "hamming";
    case Window::blackman: return "blackman";
    case Window::boxcar: return "boxcar";
  }
  return "?";
}
std::string to_string(Detrend d) {
  switch (d) {
    case Detrend::none: return "none";
    case Detrend::constant: return "constant";
    case Detrend::linear: return "linear";
  }
  return "?";
}
std::string to_string(Scaling s) { return s == Scaling::density ? "density" : "spectrum"; }

}  // namespace rheovane::analysis
