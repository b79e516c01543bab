// DemRig: the four virtual instruments and the simulation clock over one DEM scene.
#include "rheovane/dem/dem_rig.hpp"

#include <cmath>
#include <deque>
#include <mutex>
#include <numbers>
#include <sstream>

#include "rheovane/dem/scene_builder.hpp"
#include "rheovane/dem/scene_values.hpp"

namespace rheovane::dem {
namespace {

using hal::MotorReadback;
using hal::Outcome;
using hal::ReadResult;
using hal::Sample;
using hal::ShakerReadback;
using hal::Status;

// Samples produced by the simulation thread and drained by the daemon, under one lock.
class SampleQueue {
 public:
  void push(Sample s) {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= kMax) {
      queue_.pop_front();  // bounded: a reader that never drains cannot exhaust memory
      ++dropped_;
    }
    queue_.push_back(s);
  }
  ReadResult drain(std::span<Sample> out) {
    std::lock_guard lock(mutex_);
    ReadResult r;
    while (r.count < out.size() && !queue_.empty()) {
      out[r.count++] = queue_.front();
      queue_.pop_front();
    }
    r.more = !queue_.empty();
    r.status_code = static_cast<std::uint8_t>(Status::ok);
    return r;
  }

 private:
  static constexpr std::size_t kMax = 4'000'000;
  std::mutex mutex_;
  std::deque<Sample> queue_;
  std::uint64_t dropped_ = 0;
};

class DemRig;

class DemShaker final : public hal::ShakerDrive {
 public:
  explicit DemShaker(DemRig& rig) : rig_(rig) {}
  std::string name() const override { return "shaker (DEM container drive)"; }
  std::string endpoint() const override { return "dem://container"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override { off(); return Outcome::success(); }
  Outcome set_sine(double frequency_hz, double amplitude_m) override;
  Outcome off() override;
  Outcome readback(ShakerReadback& out) override;

 private:
  DemRig& rig_;
};

class DemMotor final : public hal::MotorSupply {
 public:
  explicit DemMotor(DemRig& rig) : rig_(rig) {}
  std::string name() const override { return "motor supply (DEM vane torque)"; }
  std::string endpoint() const override { return "dem://motor"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override { set_output(false); return Outcome::success(); }
  Outcome set_voltage(double volts) override;
  Outcome set_current_limit(double amps) override;
  Outcome set_output(bool on) override;
  Outcome measure(MotorReadback& out) override;

 private:
  DemRig& rig_;
};

class DemAngle final : public hal::AngleSensor {
 public:
  DemAngle(SampleQueue& q, double rate) : q_(q), rate_(rate) {}
  std::string name() const override { return "vane encoder (DEM)"; }
  std::string endpoint() const override { return "dem://vane"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override { return Outcome::success(); }
  ReadResult read(std::span<Sample> out) override { return q_.drain(out); }
  double nominal_rate_hz() const override { return rate_; }
  double resolution_rad() const override { return 0.0; }  // unquantised: the DEM angle itself

 private:
  SampleQueue& q_;
  double rate_;
};

class DemDisplacement final : public hal::DisplacementSensor {
 public:
  DemDisplacement(SampleQueue& q, double rate) : q_(q), rate_(rate) {}
  std::string name() const override { return "top-plate laser (DEM)"; }
  std::string endpoint() const override { return "dem://top-plate"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override { return Outcome::success(); }
  ReadResult read(std::span<Sample> out) override { return q_.drain(out); }
  double nominal_rate_hz() const override { return rate_; }
  double resolution_m() const override { return 0.0; }

 private:
  SampleQueue& q_;
  double rate_;
};

class DemRig final : public hal::Rig {
 public:
  DemRig(const toml::table& table, std::uint64_t seed, double pace)
      : scene_(build_dem_scene(table, seed)),
        angle_rate_(scene_value(table, "sensors.angle_rate_hz", 500.0, 1.0, 1e6)),
        disp_rate_(scene_value(table, "sensors.displacement_rate_hz", 1500.0, 1.0, 1e6)),
        clock_([this](double t) { advance_to(t); }, pace),
        shaker_(*this), motor_(*this), angle_(angle_q_, angle_rate_), disp_(disp_q_, disp_rate_) {
    // Settle with the drive off; the daemon's shaker commands then set the vibration.
    const double amp = scene_.drive_amplitude, freq = scene_.drive_frequency;
    scene_.drive_amplitude = 0.0;
    settle_and_start_drive(scene_);
    scene_.drive_amplitude = amp;
    scene_.drive_frequency = freq;
    tau3_si_ = scene_value(table, "rig.torque_at_3v_nm", 6e-3, 0.0, 10.0);
    t_origin_ = scene_.system->time();
    z_ref_ = top_z();
    if (scene_.geometry == "seed_box") torque_per_volt_ = 0.0;  // the box's probe is pulled by F, not a motor
  }

  std::string description() const override {
    std::ostringstream os;
    os << "DEM virtual rig '" << scene_.name << "' (" << scene_.geometry << ", " << scene_.system->grain_count()
       << " grains, dt = " << scene_.units.time_to_si(scene_.system->config().dt) << " s)";
    std::lock_guard lock(set_mutex_);
    if (!failure_.empty()) os << " STOPPED: " << failure_;
    return os.str();
  }
  hal::Clock& clock() override { return clock_; }
  hal::ShakerDrive& shaker() override { return shaker_; }
  hal::MotorSupply& motor() override { return motor_; }
  hal::AngleSensor& angle() override { return angle_; }
  hal::DisplacementSensor& displacement() override { return disp_; }

  // Setpoints, applied at the next step boundary.
  Outcome set_drive(double f_hz, double a_m) {
    if (!std::isfinite(f_hz) || !std::isfinite(a_m) || f_hz < 0.0 || a_m < 0.0) {
      std::ostringstream os;
      os << "shaker (DEM container drive) at dem://container: set sine f = " << f_hz << " Hz, A = " << a_m
         << " m refused (both must be finite and >= 0)";
      return Outcome::failure(Status::out_of_range, os.str());
    }
    std::lock_guard lock(set_mutex_);
    freq_hz_ = f_hz;
    amp_m_ = a_m;
    drive_on_ = true;
    dirty_ = true;
    if (failure_.empty()) return Outcome::success();
    // The setpoint is kept (the readback shows it) but the model no longer advances.
    return Outcome::failure(Status::error, "shaker (DEM container drive) at dem://container: the DEM model has "
                                           "stopped (" + failure_ + "); it no longer advances and its samples are flagged invalid");
  }
  Outcome drive_off() {
    std::lock_guard lock(set_mutex_);
    drive_on_ = false;
    dirty_ = true;
    return Outcome::success();
  }
  void readback(ShakerReadback& out) {
    std::lock_guard lock(set_mutex_);
    out = {freq_hz_, amp_m_, drive_on_};
  }
  Outcome set_motor(double volts, bool on) {
    if (!std::isfinite(volts) || std::fabs(volts) > 50.0) {
      std::ostringstream os;
      os << "motor supply (DEM vane torque) at dem://motor: voltage " << volts << " V is outside -50..50 V";
      return Outcome::failure(Status::out_of_range, os.str());
    }
    std::lock_guard lock(set_mutex_);
    volts_ = volts;
    motor_on_ = on;
    dirty_ = true;
    return Outcome::success();
  }
  void motor_state(double& volts, bool& on) {
    std::lock_guard lock(set_mutex_);
    volts = volts_;
    on = motor_on_;
  }
  Outcome limit(double amps) {
    if (!(amps >= 0.0)) {
      std::ostringstream os;
      os << "motor supply (DEM vane torque) at dem://motor: current limit " << amps << " A must be >= 0";
      return Outcome::failure(Status::out_of_range, os.str());
    }
    std::lock_guard lock(set_mutex_);
    current_limit_ = amps;
    return Outcome::success();
  }
  double torque_si() {
    std::lock_guard lock(set_mutex_);
    return motor_on_ ? tau3_si_ * volts_ / 3.0 : 0.0;
  }

 private:
  double top_z() const {
    if (scene_.top < 0) return 0.0;
    return scene_.system->body(scene_.top).ref.z;
  }
  double vane_angle() const {
    if (scene_.vane >= 0) return scene_.system->body(scene_.vane).angle;
    if (scene_.probe >= 0) return scene_.system->body(scene_.probe).ref.x;  // lever arm 1 d
    return 0.0;
  }
  void apply_setpoints() {
    std::lock_guard lock(set_mutex_);
    if (!dirty_) return;
    const Units& u = scene_.units;
    System& sys = *scene_.system;
    if (drive_on_) sys.set_drive(u.length_from_si(amp_m_), u.frequency_from_si(freq_hz_));
    else sys.set_drive(0.0, 0.0);
    if (scene_.vane >= 0) sys.body(scene_.vane).external_torque = motor_on_ ? torque_per_volt_ * volts_ : 0.0;
    dirty_ = false;
  }
  void advance_to(double t_si) {
    System& sys = *scene_.system;
    const Units& u = scene_.units;
    const double dt = sys.config().dt;
    while (true) {
      const double now_si = u.time_to_si(sys.time() - t_origin_);
      // Record every sample instant already reached.
      while (next_angle_ <= now_si + 1e-12) {
        angle_q_.push({now_si, stopped_ ? 0.0 : vane_angle(), !stopped_});
        next_angle_ += 1.0 / angle_rate_;
      }
      while (next_disp_ <= now_si + 1e-12) {
        disp_q_.push({now_si, stopped_ ? 0.0 : u.length_to_si(top_z() - z_ref_), !stopped_});
        next_disp_ += 1.0 / disp_rate_;
      }
      if (now_si >= t_si - 1e-15) break;
      const double next = std::min({t_si, next_angle_, next_disp_});
      auto steps = static_cast<std::uint64_t>(std::ceil((u.time_from_si(next) + t_origin_ - sys.time()) / dt - 1e-9));
      if (steps == 0) steps = 1;
      if (stopped_) {
        // A stopped model still keeps time, with samples flagged invalid, so the daemon can see it.
        t_origin_ -= static_cast<double>(steps) * dt;
        continue;
      }
      apply_setpoints();
      try {
        sys.run(steps);
      } catch (const DemRefusal& e) {
        std::lock_guard lock(set_mutex_);
        failure_ = e.what();
        stopped_ = true;
      }
    }
  }

  DemScene scene_;
  double angle_rate_, disp_rate_;
  double t_origin_ = 0.0, z_ref_ = 0.0;
  double next_angle_ = 0.0, next_disp_ = 0.0;
  std::string failure_;     // why the model stopped (under set_mutex_)
  bool stopped_ = false;    // the clock thread's own copy of "failure_ is set"
  SampleQueue angle_q_, disp_q_;
  mutable std::mutex set_mutex_;
  bool dirty_ = false, drive_on_ = false, motor_on_ = false;
  double freq_hz_ = 0.0, amp_m_ = 0.0, volts_ = 0.0, current_limit_ = 1.0;
  double tau3_si_ = 6e-3;
  double torque_per_volt_ = scene_.torque_per_volt;
  hal::SimulationClock clock_;
  DemShaker shaker_;
  DemMotor motor_;
  DemAngle angle_;
  DemDisplacement disp_;

  friend class DemShaker;
  friend class DemMotor;
};

Outcome DemShaker::set_sine(double f, double a) { return rig_.set_drive(f, a); }
Outcome DemShaker::off() { return rig_.drive_off(); }
Outcome DemShaker::readback(ShakerReadback& out) { rig_.readback(out); return Outcome::success(); }

Outcome DemMotor::set_voltage(double volts) {
  double v = 0.0;
  bool on = false;
  rig_.motor_state(v, on);
  return rig_.set_motor(volts, on);
}
Outcome DemMotor::set_current_limit(double amps) { return rig_.limit(amps); }
Outcome DemMotor::set_output(bool on_now) {
  double v = 0.0;
  bool on = false;
  rig_.motor_state(v, on);
  return rig_.set_motor(v, on_now);
}
Outcome DemMotor::measure(MotorReadback& out) {
  double v = 0.0;
  bool on = false;
  rig_.motor_state(v, on);
  // A dc motor's current follows its torque: I = tau / K_t, K_t = 0.02 N m/A (an emulated figure).
  out = {v, on ? std::fabs(rig_.torque_si()) / 0.02 : 0.0, on};
  return Outcome::success();
}

}  // namespace

std::unique_ptr<hal::Rig> make_dem_rig(const toml::table& scene, std::uint64_t seed, double pace) {
  SceneKeyRecorder keys;
  auto rig = std::make_unique<DemRig>(scene, seed, pace);
  keys.refuse_unread(scene, kDemRigSceneTables);
  return rig;
}

}  // namespace rheovane::dem
