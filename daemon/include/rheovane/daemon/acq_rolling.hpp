#pragma once
// Rolling estimates over the last ~0.2 s of a stream, for the live monitor (acq_monitor.hpp):
// the drive line's amplitude in Delta Z (a lock-in at the point's frequency) and the vane's
// angular velocity (a least-squares slope of theta). Both keep a few sub-blocks of sums and add
// the newest ones up, so the estimate moves every sub-block (0.05 s by default) and costs a few
// additions per sample: no allocation, no history of samples. The analysis thread owns them.
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>

namespace rheovane::daemon::acq {

// Sub-blocks of sums: `Sums` must offer operator+= and a default (zero) state.
template <class Sums, std::size_t Blocks = 4>
class RollingBlocks {
 public:
  explicit RollingBlocks(double block_s = 0.05) : block_s_(block_s) {}
  void reset() {
    blocks_ = {};
    next_ = filled_ = 0;
    current_ = {};
    block_end_.reset();
  }
  // The sums of the block that `t_s` falls in (a new block starts every block_s of sample time).
  Sums& at(double t_s) {
    if (block_end_ && t_s - *block_end_ >= span_s()) reset();  // a silence longer than the span
    if (!block_end_) block_end_ = t_s + block_s_;
    while (t_s >= *block_end_) {
      blocks_[next_] = current_;
      next_ = (next_ + 1) % Blocks;
      filled_ = filled_ < Blocks ? filled_ + 1 : Blocks;
      current_ = {};
      *block_end_ += block_s_;
    }
    return current_;
  }
  // The completed blocks added up (the newest Blocks of them); empty until one is complete.
  [[nodiscard]] std::optional<Sums> total() const {
    if (filled_ == 0) return std::nullopt;
    Sums s{};
    for (std::size_t i = 0; i < filled_; ++i) s += blocks_[i];
    return s;
  }
  [[nodiscard]] double span_s() const { return block_s_ * static_cast<double>(Blocks); }

 private:
  double block_s_;
  std::array<Sums, Blocks> blocks_{};
  std::size_t next_ = 0, filled_ = 0;
  Sums current_{};
  std::optional<double> block_end_;
};

// Amplitude of the line at f in a signal, fitted with its mean removed (the plate's lift and the
// laser's offset would otherwise leak into a short window).
class RollingLockIn {
 public:
  struct Sums {
    double n = 0, v = 0, c = 0, s = 0, vc = 0, vs = 0;
    Sums& operator+=(const Sums& o) {
      n += o.n, v += o.v, c += o.c, s += o.s, vc += o.vc, vs += o.vs;
      return *this;
    }
  };
  explicit RollingLockIn(double block_s = 0.05) : blocks_(block_s) {}
  // A new frequency (a new point): phases are taken from t_ref_s on.
  void reset(double f_hz, double t_ref_s) {
    f_hz_ = f_hz;
    t_ref_s_ = t_ref_s;
    blocks_.reset();
  }
  void add(double t_s, double value) {
    const double ph = 2.0 * std::numbers::pi * f_hz_ * (t_s - t_ref_s_);
    const double c = std::cos(ph), s = std::sin(ph);
    Sums& b = blocks_.at(t_s);
    b.n += 1, b.v += value, b.c += c, b.s += s, b.vc += value * c, b.vs += value * s;
  }
  [[nodiscard]] double frequency_hz() const { return f_hz_; }
  // Peak amplitude of the f line, in the signal's unit; empty before a block is complete.
  [[nodiscard]] std::optional<double> amplitude() const {
    const auto t = blocks_.total();
    if (!t || t->n < 8) return std::nullopt;
    const double mean = t->v / t->n;
    return 2.0 * std::hypot(t->vc - mean * t->c, t->vs - mean * t->s) / t->n;
  }

 private:
  RollingBlocks<Sums> blocks_;
  double f_hz_ = 0.0, t_ref_s_ = 0.0;
};

// Least-squares slope of a signal against time (theta -> omega), times taken from a reference
// so the sums keep their precision over a long run.
class RollingSlope {
 public:
  struct Sums {
    double n = 0, t = 0, v = 0, tt = 0, tv = 0;
    Sums& operator+=(const Sums& o) {
      n += o.n, t += o.t, v += o.v, tt += o.tt, tv += o.tv;
      return *this;
    }
  };
  explicit RollingSlope(double block_s = 0.05) : blocks_(block_s) {}
  void reset() {
    blocks_.reset();
    t_ref_s_.reset();
    v_ref_.reset();
  }
  void add(double t_s, double value) {
    if (!t_ref_s_) t_ref_s_ = t_s, v_ref_ = value;
    const double t = t_s - *t_ref_s_, v = value - *v_ref_;
    Sums& b = blocks_.at(t_s);
    b.n += 1, b.t += t, b.v += v, b.tt += t * t, b.tv += t * v;
  }
  [[nodiscard]] std::optional<double> slope() const {
    const auto s = blocks_.total();
    if (!s || s->n < 3) return std::nullopt;
    const double d = s->n * s->tt - s->t * s->t;
    if (!(d > 0.0)) return std::nullopt;
    return (s->n * s->tv - s->t * s->v) / d;
  }

 private:
  RollingBlocks<Sums> blocks_;
  std::optional<double> t_ref_s_, v_ref_;
};

}  // namespace rheovane::daemon::acq
