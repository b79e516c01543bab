#pragma once
// Streaming omega and Welch spectrum for the live loop: each new sample costs O(1) amortised,
// each completed segment one FFT, memory does not grow with the record (O(log n) blocking
// levels for omega, one segment for Welch), and the result equals the batch functions'
// (estimate_omega, welch(Series)) on the same data.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "rheovane/analysis/omega.hpp"
#include "rheovane/analysis/welch.hpp"

namespace rheovane::analysis {

namespace detail {
class Unwrapper;
class SlopeLadder;
}

// Double-double accumulator (about 32 significant digits), used where a running sum must
// survive heavy cancellation.
struct DoubleDouble {
  double hi = 0.0, lo = 0.0;
};

class StreamingOmega {
 public:
  // The first provisional_samples valid samples are kept and fitted to give a provisional line;
  // later sums are taken about that line, which keeps the double-double sums well conditioned
  // for records of 1e8 samples and more. Before that many samples, estimate() is the batch fit.
  explicit StreamingOmega(OmegaOptions options = {}, std::size_t provisional_samples = 65536);
  StreamingOmega(const StreamingOmega& other);
  StreamingOmega& operator=(const StreamingOmega& other);
  StreamingOmega(StreamingOmega&&) noexcept = default;
  StreamingOmega& operator=(StreamingOmega&&) noexcept = default;
  ~StreamingOmega() = default;

  // Samples must come in time order: one older than the last valid sample is dropped and
  // counted in rejected(). Flagged or non-finite samples are skipped, as the batch does.
  void add(double t_s, double theta_rad, bool valid = true);
  void add(const Series& s);
  [[nodiscard]] OmegaEstimate estimate() const;
  [[nodiscard]] std::size_t size() const { return n_; }  // valid samples taken
  [[nodiscard]] std::size_t rejected() const { return rejected_; }
  void reset();

  struct Moments {  // of provisional residuals, t relative to the first sample
    std::array<DoubleDouble, 6> m{};  // n, sum t, sum y, sum t^2, sum t y, sum y^2
  };

 private:
  void push(double t, double y);
  void start_streaming();
  void add_block(std::size_t level, const Moments& b);
  void flush_chunk();                 // a full chunk: levels below kChunkLevel in plain double
  void feed_exact(double dt, double r);  // one sample through the double-double path
  [[nodiscard]] OmegaEstimate finish() const;

  // Samples are taken in chunks of 2^kChunkLevel; blocks smaller than a chunk are summed in
  // double inside it (short sums, no cancellation to fear), larger ones in double-double.
  static constexpr std::size_t kChunkLevel = 10;
  static constexpr std::size_t kChunk = std::size_t{1} << kChunkLevel;

  OmegaOptions options_;
  std::size_t provisional_;
  std::size_t n_ = 0, rejected_ = 0;
  double last_t_ = 0.0;
  std::shared_ptr<detail::Unwrapper> unwrapper_;  // deep-copied on copy
  // Buffer phase.
  std::vector<double> bt_, by_;
  // Streaming phase.
  bool streaming_ = false;
  double t_ref_ = 0.0, y_ref_ = 0.0, b0_ = 0.0;
  Moments total_;
  std::vector<Moments> open_;                      // open_[k]: unpaired part of the level-k block
  std::vector<std::array<DoubleDouble, 15>> sq_;   // per level: sum over blocks of m m^T
  std::vector<double> chunk_dt_, chunk_r_;         // the current chunk, provisional frame
  std::shared_ptr<detail::SlopeLadder> ladder_;    // batch means, for records the blocking cannot resolve
};

class StreamingWelch {
 public:
  explicit StreamingWelch(WelchOptions options);  // throws as welch() for bad options
  ~StreamingWelch();
  StreamingWelch(StreamingWelch&&) noexcept;
  StreamingWelch& operator=(StreamingWelch&&) noexcept;

  // A non-finite or flagged sample keeps every segment that holds it out of the average.
  void add(double x, bool valid = true);
  void add(std::span<const double> xs);
  // The average so far; with fewer samples than nperseg, the batch result for the samples seen
  // (nperseg shrinks to their number, as scipy does).
  [[nodiscard]] Spectrum spectrum() const;
  [[nodiscard]] std::size_t segments() const;
  [[nodiscard]] std::size_t samples() const;
  void reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rheovane::analysis
