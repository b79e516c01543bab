#pragma once
// Internal: FFTW real-to-complex plans, made once per length and reused. The planner is not
// thread-safe, so plan creation is serialised by a mutex; execution with
// fftw_execute_dft_r2c on fresh (fftw_malloc-aligned) arrays is safe from any thread.
#include <complex>
#include <cstddef>
#include <memory>
#include <vector>

namespace rheovane::analysis::detail {

// Aligned work buffers for one length; each thread or object keeps its own.
class R2C {
 public:
  explicit R2C(std::size_t n);
  ~R2C();
  R2C(const R2C&) = delete;
  R2C& operator=(const R2C&) = delete;

  [[nodiscard]] std::size_t size() const { return n_; }
  double* input() { return in_; }
  // Transforms input() (n reals); returns n/2 + 1 complex bins as interleaved re, im.
  const double* execute();

 private:
  std::size_t n_;
  void* plan_;  // fftw_plan, owned by the cache
  double* in_;
  double* out_;  // fftw_complex
};

// Number of distinct plan lengths cached so far (for tests and diagnostics).
std::size_t plan_cache_size();

// One Welch segment: detrend, window, FFT, |X|^2 scaled and one-sided doubled, added to acc.
struct SegmentProcessor {
  SegmentProcessor(std::size_t nperseg, int window, int detrend, int scaling, double fs);
  void add_segment(const double* x, std::vector<double>& acc);

  std::size_t nperseg;
  int detrend;
  std::vector<double> window;
  double scale;
  R2C fft;
};

}  // namespace rheovane::analysis::detail
