#pragma once
// A minimal kinematic hal::Rig for driver tests: the plate follows the shaker setpoint
// exactly (z = A sin 2 pi f t), the vane turns at omega = gain * motor volts. It stands in
// for the lead's surrogate so the wire tests do not depend on its physics; it records every
// setpoint so a test can check what reached the "hardware".
#include <cmath>
#include <deque>
#include <mutex>
#include <numbers>

#include "rheovane/hal/rig.hpp"

namespace rheovane::testing {

class FakeRig final : public hal::Rig {
 public:
  explicit FakeRig(double sample_rate_hz = 2000.0, double rad_per_s_per_volt = 2.0)
      : rate_(sample_rate_hz), gain_(rad_per_s_per_volt) {}

  struct Shaker final : hal::ShakerDrive {
    FakeRig* rig;
    explicit Shaker(FakeRig* r) : rig(r) {}
    std::string name() const override { return "fake shaker"; }
    std::string endpoint() const override { return "memory"; }
    hal::Outcome init() override { return {}; }
    hal::Outcome safe_off() override { off(); return {}; }
    hal::Outcome set_sine(double f, double a) override {
      std::lock_guard l(rig->m_);
      rig->sb_ = {f, a, true};
      ++rig->shaker_calls_;
      return {};
    }
    hal::Outcome off() override {
      std::lock_guard l(rig->m_);
      rig->sb_.output_on = false;
      ++rig->shaker_calls_;
      return {};
    }
    hal::Outcome readback(hal::ShakerReadback& o) override {
      std::lock_guard l(rig->m_);
      o = rig->sb_;
      return {};
    }
  };
  struct Motor final : hal::MotorSupply {
    FakeRig* rig;
    explicit Motor(FakeRig* r) : rig(r) {}
    std::string name() const override { return "fake motor"; }
    std::string endpoint() const override { return "memory"; }
    hal::Outcome init() override { return {}; }
    hal::Outcome safe_off() override { set_output(false); return {}; }
    hal::Outcome set_voltage(double v) override { std::lock_guard l(rig->m_); rig->mb_.voltage_v = v; return {}; }
    hal::Outcome set_current_limit(double a) override { std::lock_guard l(rig->m_); rig->limit_a_ = a; return {}; }
    hal::Outcome set_output(bool on) override { std::lock_guard l(rig->m_); rig->mb_.output_on = on; return {}; }
    hal::Outcome measure(hal::MotorReadback& o) override {
      std::lock_guard l(rig->m_);
      o = rig->mb_;
      o.current_a = o.output_on ? 0.1 * o.voltage_v : 0.0;  // a 10-ohm winding
      if (!o.output_on) o.voltage_v = 0.0;
      return {};
    }
  };
  struct Stream final : hal::AngleSensor {
    FakeRig* rig;
    std::deque<hal::Sample>* q;
    std::string n;
    Stream(FakeRig* r, std::deque<hal::Sample>* qq, std::string nn) : rig(r), q(qq), n(std::move(nn)) {}
    std::string name() const override { return n; }
    std::string endpoint() const override { return "memory"; }
    hal::Outcome init() override { return {}; }
    hal::Outcome safe_off() override { return {}; }
    hal::ReadResult read(std::span<hal::Sample> out) override {
      std::lock_guard l(rig->m_);
      hal::ReadResult r;
      while (r.count < out.size() && !q->empty()) {
        out[r.count++] = q->front();
        q->pop_front();
      }
      r.more = !q->empty();
      return r;
    }
    double nominal_rate_hz() const override { return rig->rate_; }
    double resolution_rad() const override { return 0.0; }
  };
  struct Height final : hal::DisplacementSensor {
    Stream s;
    Height(FakeRig* r, std::deque<hal::Sample>* q) : s(r, q, "fake laser") {}
    std::string name() const override { return s.name(); }
    std::string endpoint() const override { return "memory"; }
    hal::Outcome init() override { return {}; }
    hal::Outcome safe_off() override { return {}; }
    hal::ReadResult read(std::span<hal::Sample> out) override { return s.read(out); }
    double nominal_rate_hz() const override { return s.nominal_rate_hz(); }
    double resolution_m() const override { return 0.0; }
  };

  std::string description() const override { return "fake kinematic rig (tests)"; }
  hal::Clock& clock() override { return clock_; }
  hal::ShakerDrive& shaker() override { return shaker_; }
  hal::MotorSupply& motor() override { return motor_; }
  hal::AngleSensor& angle() override { return angle_; }
  hal::DisplacementSensor& displacement() override { return height_; }

  hal::ShakerReadback shaker_state() { std::lock_guard l(m_); return sb_; }
  hal::MotorReadback motor_state() { std::lock_guard l(m_); return mb_; }
  int shaker_calls() { std::lock_guard l(m_); return shaker_calls_; }
  double omega() { std::lock_guard l(m_); return mb_.output_on ? gain_ * mb_.voltage_v : 0.0; }

 private:
  void advance(double t) {
    std::lock_guard l(m_);
    while (next_t_ <= t) {
      double dt = 1.0 / rate_;
      theta_ += (mb_.output_on ? gain_ * mb_.voltage_v : 0.0) * dt;
      double z = sb_.output_on ? sb_.amplitude_m * std::sin(2 * std::numbers::pi * sb_.frequency_hz * next_t_) : 0.0;
      if (angles_.size() < 100000) angles_.push_back({next_t_, theta_, true});
      if (heights_.size() < 100000) heights_.push_back({next_t_, z, true});
      next_t_ += dt;
    }
  }

  double rate_, gain_;
  std::mutex m_;
  hal::ShakerReadback sb_;
  hal::MotorReadback mb_;
  double limit_a_ = 0.0;
  int shaker_calls_ = 0;
  double theta_ = 0.0, next_t_ = 0.0;
  std::deque<hal::Sample> angles_, heights_;
  hal::SimulationClock clock_{[this](double t) { advance(t); }};
  Shaker shaker_{this};
  Motor motor_{this};
  Stream angle_{this, &angles_, "fake encoder"};
  Height height_{this, &heights_};
};

}  // namespace rheovane::testing
