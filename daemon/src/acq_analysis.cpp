#include "rheovane/daemon/acq_analysis.hpp"

#include <cmath>
#include <numbers>

namespace rheovane::daemon::acq {
namespace {

constexpr auto theta = static_cast<std::size_t>(StreamId::theta);
constexpr auto dz = static_cast<std::size_t>(StreamId::dz);

// Welch is run at fs = 1 while the window streams in (its rate is only known exactly once the
// window's stamps are all in, as the batch takes it); densities scale as 1/fs, bins as fs.
analysis::Spectrum rescale(analysis::Spectrum s, double fs) {
  for (double& f : s.frequency_hz) f *= fs;
  for (double& p : s.power) p /= fs;
  return s;
}

json spectrum_json(const analysis::Spectrum& s) {
  return {{"frequency_hz", s.frequency_hz}, {"power_mm2_per_hz", s.power}, {"segments", s.segments}};
}

json optional_json(bool known, double value) { return known ? json(value) : json(nullptr); }

}  // namespace

// ---------------------------------------------------------------- the board

void AnalysisBoard::configure(std::size_t nperseg, const SettleOptions& settle) {
  std::lock_guard lock(mutex_);
  results_.clear();
  nperseg_ = nperseg;
  settle_ = settle;
}

std::pair<SettleOptions, std::size_t> AnalysisBoard::settings() const {
  std::lock_guard lock(mutex_);
  return {settle_, nperseg_};
}

void AnalysisBoard::post_result(PointAnalysis&& result) {
  std::lock_guard lock(mutex_);
  results_[result.index] = std::move(result);
  cv_.notify_all();
}

std::optional<PointAnalysis> AnalysisBoard::wait_point(int index, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  if (!cv_.wait_for(lock, timeout, [&] { return results_.count(index) > 0; })) return std::nullopt;
  PointAnalysis a = std::move(results_[index]);
  results_.erase(index);
  return a;
}

void AnalysisBoard::post_live(const LiveState& state) {
  std::lock_guard lock(mutex_);
  live_ = state;
  cv_.notify_all();
}

LiveState AnalysisBoard::wait_live(double t_s, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  cv_.wait_for(lock, timeout, [&] { return live_.theta_processed_s && *live_.theta_processed_s >= t_s; });
  return live_;
}

void AnalysisBoard::post_drive(const DriveEstimate& drive) {
  std::lock_guard lock(mutex_);
  drive_ = drive;
}

DriveEstimate AnalysisBoard::drive() const {
  std::lock_guard lock(mutex_);
  return drive_;
}

// ---------------------------------------------------------------- the consumer

AnalysisConsumer::AnalysisConsumer(const LoopOptions& options, AnalysisBoard& board, Send send)
    : options_(options), board_(board), send_(std::move(send)), drive_lockin_(options.monitor_block_s),
      omega_slope_(options.monitor_block_s) {
  std::tie(settle_opts_, nperseg_) = board_.settings();
}

void AnalysisConsumer::pass(std::size_t s, const PhaseEvent& e) {
  if (e.run > run_) {
    // A newer run: points of earlier runs that one stream never closed are given up.
    run_ = e.run;
    std::erase_if(pending_, [&](const auto& entry) { return entry.first.first < e.run; });
  }
  switch (e.kind) {
    case PhaseEvent::Kind::point:
      on_point(s, e);
      break;
    case PhaseEvent::Kind::open:
      on_open(s, e);
      break;
    case PhaseEvent::Kind::close:
      on_close(s, e);
      break;
  }
}

void AnalysisConsumer::on_point(std::size_t s, const PhaseEvent& e) {
  StreamPoint& x = st_[s];
  x = {};
  x.point = e.index;
  x.f_hz = e.f_hz;
  x.phase = Phase::settling;
  x.next_live_t = e.t + options_.live_interval_s;
  if (s == theta) {
    std::tie(settle_opts_, nperseg_) = board_.settings();
    settle_.reset(settle_opts_);
  } else {
    drive_f_hz_ = e.f_hz;
    drive_lockin_.reset(e.f_hz, e.t);
  }
}

void AnalysisConsumer::on_open(std::size_t s, const PhaseEvent& e) {
  StreamPoint& x = st_[s];
  if (x.point != e.index) {  // opened without a point event: take the index anyway
    x = {};
    x.point = e.index;
  }
  x.phase = Phase::acquiring;
  x.t0 = e.t;
  x.count = x.invalid = x.lost = 0;
  x.next_live_t = e.t + options_.live_interval_s;
  if (s == theta) {
    omega_.reset();
    return;
  }
  analysis::WelchOptions o;
  o.fs = 1.0;
  o.nperseg = std::max<std::size_t>(nperseg_, 1);
  welch_ = std::make_unique<analysis::StreamingWelch>(o);
  welch_segments_sent_ = 0;
  last_valid_mm_.reset();
  lockin_c_ = lockin_s_ = lockin_n_ = 0.0;
}

// Each stream closes a point on its own (theta may run ahead of Delta Z); the point's analysis
// is complete once both have closed it.
void AnalysisConsumer::on_close(std::size_t s, const PhaseEvent& e) {
  StreamPoint& x = st_[s];
  if (s == dz && x.phase != Phase::acquiring) welch_.reset();  // closed without opening: no spectrum
  const std::pair<std::uint32_t, int> key{e.run, e.index};
  Pending& p = pending_[key];
  p.result.index = e.index;
  if (s == theta) {
    close_theta(p.result, e.t);
  } else {
    close_dz(p.result);
  }
  x.phase = Phase::idle;
  if (++p.closed < static_cast<int>(stream_count)) return;
  PointAnalysis done = std::move(p.result);
  pending_.erase(key);
  if (e.run == run_) board_.post_result(std::move(done));
}

void AnalysisConsumer::close_theta(PointAnalysis& r, double t1) {
  const StreamPoint& x = st_[theta];
  r.t0 = x.t0;
  r.t1 = t1;
  r.omega = omega_.estimate();
  r.theta_count = x.count;
  r.invalid_theta = x.invalid;
  r.lost_theta = x.lost;
}

void AnalysisConsumer::close_dz(PointAnalysis& r) {
  const StreamPoint& x = st_[dz];
  r.dz_count = x.count;
  r.invalid_dz = x.invalid;
  r.lost_dz = x.lost;
  const double fs = dz_rate_hz();
  if (welch_ && welch_->samples() >= 8 && fs > 0.0) r.spectrum = rescale(welch_->spectrum(), fs);
  if (lockin_n_ > 0) {
    r.drive_phase_rad = std::atan2(lockin_c_, lockin_s_);
    r.drive_amplitude_m = 2.0 * std::hypot(lockin_c_, lockin_s_) / lockin_n_;
  } else {
    r.drive_phase_rad = std::nan("");
  }
}

double AnalysisConsumer::dz_rate_hz() const {
  const StreamPoint& d = st_[dz];
  return d.count > 1 && d.t_last > d.t_first ? static_cast<double>(d.count - 1) / (d.t_last - d.t_first) : 0.0;
}

void AnalysisConsumer::take(std::size_t s, const hal::Sample& v) {
  update_drive(s, v);
  if (signals_.add(s, v.t_s, v.value, v.valid)) send_signals_frame();
  if (s == theta) {
    take_theta(v);
  } else {
    take_dz(v);
  }
}

void AnalysisConsumer::take_theta(const hal::Sample& v) {
  StreamPoint& x = st_[theta];
  if (x.phase == Phase::settling) {
    settle_.add(v.t_s, v.value, v.valid);
    if (v.t_s >= x.next_live_t) {
      send_omega_frame(v.t_s, Phase::settling);
      x.next_live_t = v.t_s + options_.live_interval_s;
    }
    return;
  }
  if (x.phase != Phase::acquiring) return;
  omega_.add(v.t_s, v.value, v.valid);
  count(x, v);
  if (v.t_s >= x.next_live_t) {
    send_omega_frame(v.t_s, Phase::acquiring);
    x.next_live_t = v.t_s + options_.live_interval_s;
  }
}

void AnalysisConsumer::take_dz(const hal::Sample& v) {
  StreamPoint& x = st_[dz];
  if (x.phase != Phase::acquiring) return;
  if (v.valid && std::isfinite(v.value)) {
    last_valid_mm_ = v.value * 1e3;
    const double ph = 2.0 * std::numbers::pi * x.f_hz * (v.t_s - x.t0);
    lockin_c_ += v.value * std::cos(ph);
    lockin_s_ += v.value * std::sin(ph);
    lockin_n_ += 1.0;
  }
  // Flagged samples hold the last valid value, as the batch spectrum does (a flaky laser
  // would otherwise leave no clean segment at all).
  if (last_valid_mm_) welch_->add(*last_valid_mm_);
  if (welch_->segments() > welch_segments_sent_) {
    welch_segments_sent_ = welch_->segments();
    send_spectrum_frame(v.t_s);
  }
  count(x, v);
}

void AnalysisConsumer::count(StreamPoint& x, const hal::Sample& v) {
  if (x.count == 0) x.t_first = v.t_s;
  x.t_last = v.t_s;
  ++x.count;
  if (!v.valid) ++x.invalid;
  x.lost += v.lost_before;
}

std::string_view AnalysisConsumer::to_string(Phase p) {
  switch (p) {
    case Phase::idle: return "idle";
    case Phase::settling: return "settling";
    case Phase::acquiring: return "acquiring";
  }
  return "idle";
}

void AnalysisConsumer::send_omega_frame(double t_s, Phase phase) {
  const StreamPoint& x = st_[theta];
  json p = {{"point", x.point}, {"f_hz", x.f_hz}, {"t_s", t_s}, {"phase", std::string(to_string(phase))}};
  if (phase == Phase::acquiring) {
    const analysis::OmegaEstimate w = omega_.estimate();
    p["omega_rad_s"] = optional_json(w.ok, w.omega_rad_s);
    p["stderr_rad_s"] = optional_json(w.ok, w.stderr_rad_s);
    p["stderr_converged"] = w.stderr_converged;
    p["samples"] = w.samples_used;
  } else {
    p["omega_rad_s"] = optional_json(settle_.blocks_done() > 0, settle_.last_omega());
    p["stationary"] = settle_.stationary();
  }
  send_({"live.omega", std::move(p)});
}

void AnalysisConsumer::send_spectrum_frame(double t_s) {
  const StreamPoint& x = st_[dz];
  const double fs = static_cast<double>(x.count) / std::max(1e-12, t_s - x.t_first);
  json p = spectrum_json(rescale(welch_->spectrum(), fs));
  p["point"] = x.point;
  p["f_hz"] = x.f_hz;
  p["t_s"] = t_s;
  send_({"live.spectrum", std::move(p)});
}

// theta and Delta Z since the last frame, binned (live_signals.hpp), with the point they belong to
// (theta's view of it: Delta Z may lag theta by a batch).
void AnalysisConsumer::send_signals_frame() {
  const StreamPoint& x = st_[theta];
  json p = signals_.take_frame();
  p["point"] = x.point;
  p["f_hz"] = x.f_hz;
  p["phase"] = std::string(to_string(x.phase));
  send_({"live.signals", std::move(p)});
}

// The live monitor: the drive line's rolling lock-in at the point's frequency and the vane's
// rolling omega, over every valid sample, posted every monitor block of sample time.
void AnalysisConsumer::update_drive(std::size_t s, const hal::Sample& v) {
  if (v.valid && std::isfinite(v.value)) {
    if (s == theta) {
      omega_slope_.add(v.t_s, v.value);
    } else if (drive_f_hz_) {
      drive_lockin_.add(v.t_s, v.value);
    }
  }
  if (v.t_s < next_drive_post_t_) return;
  next_drive_post_t_ = v.t_s + options_.monitor_block_s;
  DriveEstimate d;
  d.at_s = v.t_s;
  d.omega_rad_s = omega_slope_.slope();
  if (drive_f_hz_) {
    d.frequency_hz = drive_f_hz_;
    d.amplitude_m = drive_lockin_.amplitude();
    if (d.amplitude_m) {
      const double w = 2.0 * std::numbers::pi * *drive_f_hz_;
      d.acceleration_m_s2 = w * w * *d.amplitude_m;
    }
  }
  board_.post_drive(d);
}

void AnalysisConsumer::post_state(bool moved, std::optional<double> theta_covered) {
  if (!theta_covered) return;
  // The drained-mark bound may lag a sample already taken: coverage never moves back.
  if (!moved && theta_covered_ && *theta_covered <= *theta_covered_) return;  // nothing new to tell
  theta_covered_ = theta_covered_ ? std::max(*theta_covered_, *theta_covered) : *theta_covered;
  LiveState l;
  l.theta_processed_s = theta_covered_;
  l.stationary = st_[theta].phase == Phase::settling && settle_.stationary();
  l.settle_omega = settle_.last_omega();
  if (st_[theta].phase == Phase::acquiring && settle_opts_.target_stderr_rad_s > 0.0) l.window_omega = omega_.estimate();
  board_.post_live(l);
}

}  // namespace rheovane::daemon::acq
