#pragma once
// Test harness for the acquisition loop: a surrogate rig, a stream wrapper that delivers in
// bursts, a sink that records (and may throttle) what storage writes, and a minimal sweep that
// drives the loop's phase events the way SweepEngine does.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

#include "rheovane/daemon/acq_loop.hpp"
#include "rheovane/sim/rig_factory.hpp"

namespace acqtest {

using namespace rheovane;
namespace acq = rheovane::daemon::acq;

inline const analysis::Series& theta_of(const acq::PointRecord& r) {
  return r.samples[static_cast<std::size_t>(acq::StreamId::theta)];
}
inline const analysis::Series& dz_of(const acq::PointRecord& r) {
  return r.samples[static_cast<std::size_t>(acq::StreamId::dz)];
}

inline std::unique_ptr<hal::Rig> surrogate(const std::string& extra = "") {
  return sim::make_virtual_rig(sim::parse_scene("[scene]\nmodel='surrogate'\nseed=3\n" + extra, "test.toml"));
}

// Holds what the inner stream gives and releases it only once the held span reaches burst_s of
// sample time: the reader sees silences, then many thousands of samples at once.
template <class Base>
class Bursty final : public Base {
 public:
  Bursty(Base& inner, double burst_s) : inner_(inner), burst_s_(burst_s) {}
  std::string name() const override { return "bursty " + inner_.name(); }
  std::string endpoint() const override { return inner_.endpoint(); }
  hal::Outcome init() override { return inner_.init(); }
  hal::Outcome safe_off() override { return inner_.safe_off(); }
  double nominal_rate_hz() const override { return inner_.nominal_rate_hz(); }
  hal::ReadResult read(std::span<hal::Sample> out) override {
    std::array<hal::Sample, 512> buf;
    for (;;) {
      const hal::ReadResult r = inner_.read(buf);
      held_.insert(held_.end(), buf.begin(), buf.begin() + r.count);
      if (!r.more) break;
    }
    if (!releasing_ && !held_.empty() && held_.back().t_s - held_.front().t_s >= burst_s_) releasing_ = true;
    hal::ReadResult r;
    if (!releasing_) return r;
    const std::size_t n = std::min(out.size(), held_.size() - pos_);
    std::copy_n(held_.begin() + static_cast<std::ptrdiff_t>(pos_), n, out.begin());
    pos_ += n;
    r.count = static_cast<std::uint32_t>(n);
    r.more = pos_ < held_.size();
    if (!r.more) {
      held_.clear();
      pos_ = 0;
      releasing_ = false;
    }
    return r;
  }
  double resolution_rad() const requires std::is_same_v<Base, hal::AngleSensor> { return inner_.resolution_rad(); }
  double resolution_m() const requires std::is_same_v<Base, hal::DisplacementSensor> { return inner_.resolution_m(); }

 private:
  Base& inner_;
  double burst_s_;
  std::vector<hal::Sample> held_;
  std::size_t pos_ = 0;
  bool releasing_ = false;
};

// Blocks its reader inside read() while the gate is closed: a reader thread the host does not
// schedule (a loaded machine), while the other stream's reader runs on.
template <class Base>
class Gated final : public Base {
 public:
  explicit Gated(Base& inner) : inner_(inner) {}
  std::string name() const override { return "gated " + inner_.name(); }
  std::string endpoint() const override { return inner_.endpoint(); }
  hal::Outcome init() override { return inner_.init(); }
  hal::Outcome safe_off() override { return inner_.safe_off(); }
  double nominal_rate_hz() const override { return inner_.nominal_rate_hz(); }
  hal::ReadResult read(std::span<hal::Sample> out) override {
    while (!open_.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return inner_.read(out);
  }
  double resolution_rad() const requires std::is_same_v<Base, hal::AngleSensor> { return inner_.resolution_rad(); }
  double resolution_m() const requires std::is_same_v<Base, hal::DisplacementSensor> { return inner_.resolution_m(); }
  void set_open(bool open) { open_.store(open); }

 private:
  Base& inner_;
  std::atomic<bool> open_{true};
};

class BurstyRig final : public hal::Rig {
 public:
  BurstyRig(std::unique_ptr<hal::Rig> inner, double burst_s)
      : inner_(std::move(inner)), angle_(inner_->angle(), burst_s), dz_(inner_->displacement(), burst_s) {}
  std::string description() const override { return "bursty " + inner_->description(); }
  hal::Clock& clock() override { return inner_->clock(); }
  hal::ShakerDrive& shaker() override { return inner_->shaker(); }
  hal::MotorSupply& motor() override { return inner_->motor(); }
  hal::AngleSensor& angle() override { return angle_; }
  hal::DisplacementSensor& displacement() override { return dz_; }

 private:
  std::unique_ptr<hal::Rig> inner_;
  Bursty<hal::AngleSensor> angle_;
  Bursty<hal::DisplacementSensor> dz_;
};

// Records every point storage writes; sleeps `delay` in each write (a slow disk).
class RecordingSink final : public acq::PointSink {
 public:
  explicit RecordingSink(std::chrono::milliseconds delay = {}) : delay_(delay) {}
  void write_point(acq::PointRecord&& p) override {
    std::this_thread::sleep_for(delay_);
    std::lock_guard lock(m);
    points.push_back(std::move(p));
  }
  std::mutex m;
  std::vector<acq::PointRecord> points;

 private:
  std::chrono::milliseconds delay_;
};

// Drives the loop as SweepEngine does, with a fixed settle: set the point, advance in 50 ms
// chunks moving the horizon, open, dwell, close, move on until the analysis is in.
inline std::vector<acq::PointAnalysis> mini_sweep(hal::Rig& rig, acq::AcquisitionLoop& loop, const std::vector<double>& f_hz,
                                                  double settle_s, double dwell_s) {
  std::vector<acq::PointAnalysis> out;
  hal::Clock& clock = rig.clock();
  auto advance = [&](double to) {
    clock.wait_until(to);
    loop.set_horizon(clock.now_s());
    return clock.now_s();
  };
  rig.motor().set_voltage(3.0);
  rig.motor().set_output(true);
  for (int i = 0; i < static_cast<int>(f_hz.size()); ++i) {
    rig.shaker().set_sine(f_hz[static_cast<std::size_t>(i)], 0.026e-3);
    double t = clock.now_s();
    loop.begin_point(i, f_hz[static_cast<std::size_t>(i)], t);
    loop.set_horizon(t);
    const double t0 = t + settle_s;
    while (t < t0) t = advance(std::min(t0, t + 0.05));
    loop.open_window(i, t);
    const double t1 = t + dwell_s;
    while (t < t1) t = advance(std::min(t1, t + 0.05));
    loop.close_window(i, t);
    std::optional<acq::PointAnalysis> a;
    for (int k = 0; k < 500 && !(a = loop.wait_point(i, std::chrono::milliseconds(20))); ++k) t = advance(t + 0.05);
    if (!a) break;
    out.push_back(*a);
  }
  rig.safe_off_all();
  return out;
}

}  // namespace acqtest
