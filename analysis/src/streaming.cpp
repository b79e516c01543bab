#include "rheovane/analysis/streaming.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "blocking.hpp"
#include "fft.hpp"
#include "unwrapper.hpp"

namespace rheovane::analysis {

namespace {

using DD = DoubleDouble;

inline DD two_sum(double a, double b) {
  const double s = a + b;
  const double bb = s - a;
  return {s, (a - (s - bb)) + (b - bb)};
}
inline DD quick_two_sum(double a, double b) {
  const double s = a + b;
  return {s, b - (s - a)};
}
inline DD dd_add(DD a, DD b) {
  DD s = two_sum(a.hi, b.hi);
  const DD t = two_sum(a.lo, b.lo);
  s.lo += t.hi;
  s = quick_two_sum(s.hi, s.lo);
  s.lo += t.lo;
  return quick_two_sum(s.hi, s.lo);
}
inline DD two_prod(double a, double b) {
  const double p = a * b;
  return {p, std::fma(a, b, -p)};
}
inline DD mul(DD a, double b) {
  const double p = a.hi * b;
  double e = std::fma(a.hi, b, -p);
  e += a.lo * b;
  return quick_two_sum(p, e);
}
inline DD mul(DD a, DD b) {
  const double p = a.hi * b.hi;
  double e = std::fma(a.hi, b.hi, -p);
  e += a.hi * b.lo + a.lo * b.hi;
  return quick_two_sum(p, e);
}
inline DD neg(DD a) { return {-a.hi, -a.lo}; }
inline DD sub(DD a, DD b) { return dd_add(a, neg(b)); }
inline DD divd(DD a, DD b) {
  const double q1 = a.hi / b.hi;
  const DD r = sub(a, mul(b, q1));
  const double q2 = r.hi / b.hi;
  return quick_two_sum(q1, q2);
}
inline double val(DD a) { return a.hi + a.lo; }

using Moments = StreamingOmega::Moments;
// Moment index: 0 n, 1 t, 2 y, 3 tt, 4 ty, 5 yy. The blocking forms use the first five.
constexpr int kLinear = 5;

void merge(Moments& into, const Moments& b) {
  for (std::size_t i = 0; i < into.m.size(); ++i) into.m[i] = dd_add(into.m[i], b.m[i]);
}

bool empty(const Moments& m) { return m.m[0].hi == 0.0; }

// Sum of m m^T over the first five moments, upper triangle, row-major.
void add_outer(std::array<DD, 15>& sq, const Moments& b) {
  double v[kLinear];
  for (int i = 0; i < kLinear; ++i) v[i] = val(b.m[static_cast<std::size_t>(i)]);
  std::size_t k = 0;
  for (int i = 0; i < kLinear; ++i)
    for (int j = i; j < kLinear; ++j) sq[k] = dd_add(sq[k], two_prod(v[i], v[j])), ++k;
}

// c^T (sum m m^T) c.
DD quad(const std::array<DD, 15>& sq, const double* c) {
  DD s{};
  std::size_t k = 0;
  for (int i = 0; i < kLinear; ++i)
    for (int j = i; j < kLinear; ++j) {
      DD term = mul(sq[k++], two_prod(c[i], c[j]));
      if (i != j) term = mul(term, 2.0);
      s = dd_add(s, term);
    }
  return s;
}

double quad_single(const Moments& b, const double* c) {
  DD s{};
  for (int i = 0; i < kLinear; ++i) s = dd_add(s, mul(b.m[static_cast<std::size_t>(i)], c[i]));
  const double v = val(s);
  return v * v;
}

}  // namespace

StreamingOmega::StreamingOmega(OmegaOptions options, std::size_t provisional_samples)
    : options_(options),
      provisional_(std::max<std::size_t>(provisional_samples, 8)),
      unwrapper_(std::make_shared<detail::Unwrapper>(options.wrap_period_rad)),
      ladder_(std::make_shared<detail::SlopeLadder>()) {}

StreamingOmega::StreamingOmega(const StreamingOmega& o) : StreamingOmega(o.options_, o.provisional_) { *this = o; }

StreamingOmega& StreamingOmega::operator=(const StreamingOmega& o) {
  if (this == &o) return *this;
  const auto u = std::make_shared<detail::Unwrapper>(*o.unwrapper_);
  options_ = o.options_;
  provisional_ = o.provisional_;
  n_ = o.n_;
  rejected_ = o.rejected_;
  last_t_ = o.last_t_;
  bt_ = o.bt_;
  by_ = o.by_;
  streaming_ = o.streaming_;
  t_ref_ = o.t_ref_;
  y_ref_ = o.y_ref_;
  b0_ = o.b0_;
  total_ = o.total_;
  open_ = o.open_;
  sq_ = o.sq_;
  chunk_dt_ = o.chunk_dt_;
  chunk_r_ = o.chunk_r_;
  unwrapper_ = u;
  ladder_ = std::make_shared<detail::SlopeLadder>(*o.ladder_);
  return *this;
}

void StreamingOmega::reset() { *this = StreamingOmega(options_, provisional_); }

void StreamingOmega::add(const Series& s) {
  const std::size_t n = std::min(s.t.size(), s.v.size());
  for (std::size_t i = 0; i < n; ++i)
    add(s.t[i], s.v[i], s.valid.empty() || (i < s.valid.size() && s.valid[i] != 0));
}

void StreamingOmega::add(double t, double theta, bool valid) {
  if (!valid || !std::isfinite(t) || !std::isfinite(theta)) return;
  if (n_ > 0 && t < last_t_) {
    ++rejected_;
    return;
  }
  const double y = unwrapper_->next(t, theta);
  last_t_ = t;
  ++n_;
  if (!streaming_) {
    bt_.push_back(t);
    by_.push_back(y);
    if (bt_.size() >= provisional_) start_streaming();
    return;
  }
  push(t, y);
}

void StreamingOmega::start_streaming() {
  // Provisional line: the batch fit on the buffered samples.
  const auto e = detail::estimate_from_clean(bt_, by_, options_);
  t_ref_ = bt_.front();
  b0_ = e.ok ? e.omega_rad_s : 0.0;
  double ym = 0.0, tm = 0.0;
  for (std::size_t i = 0; i < bt_.size(); ++i) {
    ym += by_[i] - by_.front();
    tm += bt_[i] - t_ref_;
  }
  ym /= static_cast<double>(bt_.size());
  tm /= static_cast<double>(bt_.size());
  y_ref_ = by_.front() + ym - b0_ * tm;  // provisional line value at t_ref
  streaming_ = true;
  std::vector<double> t, y;
  t.swap(bt_);
  y.swap(by_);
  for (std::size_t i = 0; i < t.size(); ++i) push(t[i], y[i]);
}

void StreamingOmega::push(double t, double y) {
  const double dt = t - t_ref_;
  const double r = (y - y_ref_) - b0_ * dt;
  ladder_->push(dt, r);
  chunk_dt_.push_back(dt);
  chunk_r_.push_back(r);
  if (chunk_dt_.size() == kChunk) flush_chunk();
}

void StreamingOmega::flush_chunk() {
  // Moments of the blocks at the current level, structure of arrays: n, t, y, tt, ty, yy.
  std::array<std::vector<double>, 6> cur;
  for (auto& c : cur) c.resize(kChunk);
  for (std::size_t i = 0; i < kChunk; ++i) {
    const double dt = chunk_dt_[i], r = chunk_r_[i];
    cur[0][i] = 1.0;
    cur[1][i] = dt;
    cur[2][i] = r;
    cur[3][i] = dt * dt;
    cur[4][i] = dt * r;
    cur[5][i] = r * r;
  }
  chunk_dt_.clear();
  chunk_r_.clear();
  while (open_.size() <= kChunkLevel + 1) {
    open_.emplace_back();
    sq_.emplace_back();
  }
  std::size_t len = kChunk;
  for (std::size_t k = 0; k < kChunkLevel; ++k) {
    double acc[15] = {};
    for (std::size_t b = 0; b < len; ++b) {
      const double v[kLinear] = {cur[0][b], cur[1][b], cur[2][b], cur[3][b], cur[4][b]};
      std::size_t q = 0;
      for (int i = 0; i < kLinear; ++i)
        for (int j = i; j < kLinear; ++j) acc[q++] += v[i] * v[j];
    }
    for (std::size_t q = 0; q < 15; ++q) sq_[k][q] = dd_add(sq_[k][q], DD{acc[q], 0.0});
    len /= 2;
    for (auto& c : cur)
      for (std::size_t b = 0; b < len; ++b) c[b] = c[2 * b] + c[2 * b + 1];
  }
  Moments chunk;
  for (std::size_t x = 0; x < 6; ++x) chunk.m[x] = {cur[x][0], 0.0};
  merge(total_, chunk);
  add_block(kChunkLevel, chunk);
}

void StreamingOmega::feed_exact(double dt, double r) {
  Moments s;
  s.m[0] = {1.0, 0.0};
  s.m[1] = {dt, 0.0};
  s.m[2] = {r, 0.0};
  s.m[3] = two_prod(dt, dt);
  s.m[4] = two_prod(dt, r);
  s.m[5] = two_prod(r, r);
  merge(total_, s);
  add_block(0, s);
}

void StreamingOmega::add_block(std::size_t level, const Moments& first) {
  // A completed block at `level` goes into that level's sums, then pairs up with its sibling;
  // a completed pair climbs one level. Each sample costs O(1) amortised (a binary counter).
  Moments b = first;
  for (;;) {
    while (open_.size() <= level + 1) {
      open_.emplace_back();
      sq_.emplace_back();
    }
    add_outer(sq_[level], b);
    Moments& sibling = open_[level + 1];
    if (empty(sibling)) {
      sibling = b;
      return;
    }
    merge(sibling, b);
    b = sibling;
    sibling = Moments{};
    ++level;
  }
}

OmegaEstimate StreamingOmega::estimate() const {
  if (!streaming_) return detail::estimate_from_clean(bt_, by_, options_);
  if (chunk_dt_.empty()) return finish();
  // The partial chunk goes through the exact per-sample path, on a copy (O(chunk) per call).
  StreamingOmega copy = *this;
  copy.chunk_dt_.clear();
  copy.chunk_r_.clear();
  for (std::size_t i = 0; i < chunk_dt_.size(); ++i) copy.feed_exact(chunk_dt_[i], chunk_r_[i]);
  return copy.finish();
}

OmegaEstimate StreamingOmega::finish() const {
  OmegaEstimate e;
  const std::size_t n = n_;
  e.samples_used = n;
  e.t_span_s = last_t_ - t_ref_;
  if (n < 3 || !(e.t_span_s > 0.0)) return e;
  const DD N = total_.m[0];
  const DD tm = divd(total_.m[1], N), ym = divd(total_.m[2], N);
  const DD sxx = sub(total_.m[3], mul(total_.m[1], tm));
  const DD sxy = sub(total_.m[4], mul(total_.m[1], ym));
  const DD syy = sub(total_.m[5], mul(total_.m[2], ym));
  const DD db = divd(sxy, sxx);
  e.omega_rad_s = b0_ + val(db);
  e.ok = true;
  const DD rss = dd_add(sub(syy, mul(mul(db, sxy), 2.0)), mul(mul(db, db), sxx));
  const double sxxd = val(sxx);
  e.naive_stderr_rad_s = std::sqrt(std::max(0.0, val(rss)) / (static_cast<double>(n) - 2.0) / sxxd);

  // S_B = TY - tm Y - ym T + tm ym n - db (TT - 2 tm T + tm^2 n), linear in (n, T, Y, TT, TY).
  const double tmd = val(tm), dbd = val(db);
  const double c[kLinear] = {val(sub(mul(tm, ym), mul(mul(tm, tm), dbd))), val(dd_add(neg(ym), mul(tm, 2.0 * dbd))),
                             -tmd, -dbd, 1.0};
  std::vector<detail::BlockLevel> levels;
  Moments partial;  // the trailing partial block at the current level
  for (std::size_t k = 0;; ++k) {
    detail::BlockLevel l;
    l.block_size = std::size_t{1} << k;
    l.blocks = (n + l.block_size - 1) / l.block_size;
    double ss = 0.0;
    if (k < sq_.size()) ss = val(quad(sq_[k], c));
    if (k > 0 && k < open_.size() && !empty(open_[k])) merge(partial, open_[k]);
    if (!empty(partial)) ss += quad_single(partial, c);
    l.sum_sq = std::max(0.0, ss);
    levels.push_back(l);
    if (l.blocks <= 1) break;
  }
  const auto choice = detail::choose_block_level(levels, n, options_.min_blocks);
  e.stderr_rad_s = std::sqrt(choice.variance_sum) / sxxd;
  e.block_size = choice.block_size;
  e.stderr_converged = choice.converged;
  if (!e.stderr_converged) {
    // As the batch estimator: batch means when the residuals' blocking cannot resolve the noise.
    std::size_t m = 0;
    const double se_bm = ladder_->stderr_of_mean(options_.min_blocks, &m);
    if (se_bm > e.stderr_rad_s) {
      e.stderr_rad_s = se_bm;
      e.block_size = m;
    }
  }
  e.stalled = std::fabs(e.omega_rad_s) <= std::max(options_.stall_threshold_rad_s, 2.0 * e.stderr_rad_s);
  return e;
}

// ---------------------------------------------------------------------------------------------

struct StreamingWelch::Impl {
  WelchOptions options;
  std::size_t nperseg, step;
  detail::SegmentProcessor proc;
  std::vector<double> buf;       // the current window, up to nperseg samples
  std::vector<std::uint8_t> ok;  // validity of buf's samples
  std::size_t bad = 0;           // invalid samples in buf
  std::vector<double> acc;
  std::size_t segments = 0, samples = 0;

  Impl(const WelchOptions& o, std::size_t n, std::size_t st)
      : options(o), nperseg(n), step(st),
        proc(n, static_cast<int>(o.window), static_cast<int>(o.detrend), static_cast<int>(o.scaling), o.fs),
        acc(n / 2 + 1, 0.0) {
    buf.reserve(n);
    ok.reserve(n);
  }
};

namespace {
std::size_t checked_step(const WelchOptions& o) {
  if (!(o.fs > 0.0) || !std::isfinite(o.fs)) throw std::invalid_argument("welch: fs must be > 0");
  if (o.nperseg == 0) throw std::invalid_argument("welch: nperseg must be > 0");
  const std::size_t nov = o.noverlap ? *o.noverlap : o.nperseg / 2;
  if (nov >= o.nperseg) throw std::invalid_argument("welch: noverlap must be less than nperseg");
  return o.nperseg - nov;
}
}  // namespace

StreamingWelch::StreamingWelch(WelchOptions options)
    : impl_(std::make_unique<Impl>(options, options.nperseg, checked_step(options))) {}
StreamingWelch::~StreamingWelch() = default;
StreamingWelch::StreamingWelch(StreamingWelch&&) noexcept = default;
StreamingWelch& StreamingWelch::operator=(StreamingWelch&&) noexcept = default;

void StreamingWelch::add(double x, bool valid) {
  Impl& s = *impl_;
  const bool good = valid && std::isfinite(x);
  s.buf.push_back(x);
  s.ok.push_back(good ? 1 : 0);
  if (!good) ++s.bad;
  ++s.samples;
  if (s.buf.size() < s.nperseg) return;
  if (s.bad == 0) {
    s.proc.add_segment(s.buf.data(), s.acc);
    ++s.segments;
  }
  // Drop the first `step` samples (O(noverlap) per segment: O(1) amortised for a fixed ratio).
  const std::size_t drop = std::min(s.step, s.buf.size());
  for (std::size_t i = 0; i < drop; ++i) s.bad -= s.ok[i] ? 0 : 1;
  s.buf.erase(s.buf.begin(), s.buf.begin() + static_cast<std::ptrdiff_t>(drop));
  s.ok.erase(s.ok.begin(), s.ok.begin() + static_cast<std::ptrdiff_t>(drop));
}

void StreamingWelch::add(std::span<const double> xs) {
  for (double x : xs) add(x, true);
}

Spectrum StreamingWelch::spectrum() const {
  const Impl& s = *impl_;
  if (s.samples < s.nperseg) {
    Series part;
    part.v = s.buf;
    part.valid = s.ok;
    part.t.assign(s.buf.size(), 0.0);
    return welch(part, s.options);
  }
  Spectrum out;
  out.segments = s.segments;
  const std::size_t nb = s.nperseg / 2 + 1;
  out.frequency_hz.resize(nb);
  for (std::size_t k = 0; k < nb; ++k)
    out.frequency_hz[k] = static_cast<double>(k) * s.options.fs / static_cast<double>(s.nperseg);
  out.power = s.acc;
  for (auto& p : out.power)
    p = s.segments > 0 ? p / static_cast<double>(s.segments) : std::numeric_limits<double>::quiet_NaN();
  return out;
}

std::size_t StreamingWelch::segments() const { return impl_->segments; }
std::size_t StreamingWelch::samples() const { return impl_->samples; }
void StreamingWelch::reset() { impl_ = std::make_unique<Impl>(impl_->options, impl_->nperseg, impl_->step); }

}  // namespace rheovane::analysis
