#include "rheovane/sim/surrogate_rig.hpp"

#include <array>
#include <cmath>
#include <deque>
#include <mutex>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "rheovane/dem/scene_values.hpp"

namespace rheovane::sim {
namespace {

using hal::Outcome;
using hal::ReadResult;
using hal::Sample;
using hal::Status;

constexpr double two_pi = 2.0 * std::numbers::pi;
// A reader that never drains must not grow memory without bound (~10 min at 1.5 kHz).
constexpr std::size_t max_buffered_samples = 1'000'000;

// Everything the instruments share: the plant state, advanced in simulation time.
struct Plant {
  SurrogateParams p;
  std::mt19937_64 rng;
  std::mutex mutex;

  // Setpoints.
  bool shaker_on = false;
  double f_hz = 0.0, amplitude_m = 0.0;
  double drive_phase0 = 0.0, drive_t0 = 0.0;
  bool motor_on = false;
  double motor_v_set = 0.0, motor_i_limit = 1.0;

  // State.
  double t = 0.0;
  double omega_mean = 0.0;  // relaxes toward the steady omega
  double omega_noise = 0.0; // Ornstein-Uhlenbeck, relative
  double theta = 0.0;
  double dilation = 0.0;    // relaxes toward the steady lift
  double sub_phase = 0.0;   // which of the two period-doubled orbits
  long long next_encoder = 1, next_laser = 1;
  std::deque<Sample> angle_out, dz_out;
  std::size_t angle_dropped = 0, dz_dropped = 0;

  explicit Plant(const SurrogateParams& params, std::uint64_t seed) : p(params), rng(seed) {}

  double drive_phase(double at) const { return drive_phase0 + two_pi * f_hz * (at - drive_t0); }
  double applied_motor_v() const {
    if (!motor_on) return 0.0;
    const double i = motor_v_set / p.motor_resistance_ohm;
    return i > motor_i_limit ? motor_i_limit * p.motor_resistance_ohm : motor_v_set;  // CC mode
  }
  double amp() const { return shaker_on ? amplitude_m : 0.0; }

  double normal() { return std::normal_distribution<double>(0.0, 1.0)(rng); }
  bool chance(double probability) {
    return probability > 0.0 && std::uniform_real_distribution<double>(0.0, 1.0)(rng) < probability;
  }

  void push(std::deque<Sample>& q, std::size_t& dropped, Sample s) {
    if (q.size() >= max_buffered_samples) {
      q.pop_front();
      ++dropped;
    }
    q.push_back(s);
  }

  void step_vane(double dt) {
    const double target = steady_omega(p, shaker_on ? f_hz : 0.0, amp(), applied_motor_v());
    omega_mean += (target - omega_mean) * (1.0 - std::exp(-dt / p.omega_relax_tau_s));
    if (p.angle_noise && omega_mean > 0.0) {
      const double a = std::exp(-dt / p.omega_noise_tau_s);
      omega_noise = a * omega_noise + std::sqrt(1.0 - a * a) * p.omega_noise_rel * normal();
    } else {
      omega_noise = 0.0;
    }
    // A jammed vane does not run backwards: the medium only ever yields in the torque's direction.
    theta += std::max(0.0, omega_mean * (1.0 + omega_noise)) * dt;
    const double lift_target = p.dz_dilation_m * fluidity(p, shaker_on ? f_hz : 0.0, amp());
    dilation += (lift_target - dilation) * (1.0 - std::exp(-dt / p.omega_relax_tau_s));
    if (chance(p.dz_phase_flip_rate_hz * dt)) sub_phase = std::numbers::pi - sub_phase;
  }

  double encoder_reading() const {
    if (!p.quantisation) return theta;
    const double step = two_pi / p.encoder_counts_per_rev;
    return std::floor(theta / step) * step;
  }

  double plate_height(double at) {
    const double a = amp();
    double z = dilation;
    if (a > 0.0) {
      const double ph = drive_phase(at);
      z += a * (std::sin(ph) + p.dz_harmonic2 * std::sin(2 * ph + 0.7) + p.dz_harmonic3 * std::sin(3 * ph + 1.3));
      if (p.subharmonics) {
        const double s = fluidity(p, f_hz, a);
        z += a * s * (p.dz_subharmonic * std::sin(0.5 * ph + sub_phase) +
                      p.dz_subharmonic3 * std::sin(1.5 * ph + 0.4 + 3.0 * sub_phase));
      }
    }
    if (p.laser_noise) z += p.laser_noise_m * normal();
    return z;
  }

  Sample laser_sample(double at) {
    double reading = plate_height(at) + p.laser_offset_m;
    bool valid = reading >= 0.0 && reading <= p.laser_range_m && !chance(p.invalid_laser_probability);
    if (p.quantisation) {
      const double step = p.laser_range_m / std::pow(2.0, p.laser_bits);
      reading = std::round(reading / step) * step;
    }
    return {at, reading - p.laser_offset_m, valid};
  }

  // Integrates the plant to t_end, emitting sensor samples on their own sample grids.
  void advance_to(double t_end) {
    std::lock_guard lock(mutex);
    const double de = 1.0 / p.encoder_rate_hz, dl = 1.0 / p.laser_rate_hz;
    for (;;) {
      const double te = static_cast<double>(next_encoder) * de;
      const double tl = static_cast<double>(next_laser) * dl;
      const double next = std::min(te, tl);
      if (next > t_end) break;
      if (next > t) {
        step_vane(next - t);
        t = next;
      }
      if (te <= tl) {
        push(angle_out, angle_dropped, {te, encoder_reading(), !chance(p.invalid_angle_probability)});
        ++next_encoder;
      } else {
        push(dz_out, dz_dropped, laser_sample(tl));
        ++next_laser;
      }
    }
    if (t_end > t) {
      step_vane(t_end - t);
      t = t_end;
    }
  }

  ReadResult drain(std::deque<Sample>& q, std::span<Sample> out) {
    std::lock_guard lock(mutex);
    ReadResult r;
    const std::size_t n = std::min(out.size(), q.size());
    std::copy_n(q.begin(), n, out.begin());
    q.erase(q.begin(), q.begin() + static_cast<std::ptrdiff_t>(n));
    r.count = static_cast<std::uint32_t>(n);
    r.more = !q.empty();
    r.status_code = static_cast<std::uint8_t>(Status::ok);
    return r;
  }
};

class VirtualShaker final : public hal::ShakerDrive {
 public:
  explicit VirtualShaker(Plant& plant) : plant_(plant) {}
  std::string name() const override { return "virtual shaker (surrogate)"; }
  std::string endpoint() const override { return "inproc://surrogate/shaker"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override {
    off();
    return Outcome::success();
  }
  Outcome set_sine(double f, double a) override {
    std::lock_guard lock(plant_.mutex);
    const auto& p = plant_.p;
    if (!(f >= p.min_frequency_hz && f <= p.max_frequency_hz) || !(a > 0.0 && a <= p.max_amplitude_m)) {
      std::ostringstream os;
      os << name() << " at " << endpoint() << ": set sine f = " << f << " Hz, A = " << a * 1e3
         << " mm is outside the shaker's range (" << p.min_frequency_hz << ".." << p.max_frequency_hz
         << " Hz, 0 < A <= " << p.max_amplitude_m * 1e3 << " mm)";
      return Outcome::failure(Status::out_of_range, os.str());
    }
    // Keep the drive phase continuous across setpoint changes, as a real generator does.
    const double phase_now = plant_.shaker_on ? plant_.drive_phase(plant_.t) : 0.0;
    plant_.drive_phase0 = std::fmod(phase_now, two_pi);
    plant_.drive_t0 = plant_.t;
    plant_.f_hz = f;
    plant_.amplitude_m = a;
    plant_.shaker_on = true;
    return Outcome::success();
  }
  Outcome off() override {
    std::lock_guard lock(plant_.mutex);
    plant_.shaker_on = false;
    return Outcome::success();
  }
  Outcome readback(hal::ShakerReadback& out) override {
    std::lock_guard lock(plant_.mutex);
    out = {plant_.f_hz, plant_.amplitude_m, plant_.shaker_on};
    return Outcome::success();
  }

 private:
  Plant& plant_;
};

class VirtualMotor final : public hal::MotorSupply {
 public:
  explicit VirtualMotor(Plant& plant) : plant_(plant) {}
  std::string name() const override { return "virtual motor supply (surrogate)"; }
  std::string endpoint() const override { return "inproc://surrogate/motor"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override {
    set_output(false);
    return Outcome::success();
  }
  Outcome set_voltage(double v) override {
    if (!(v >= 0.0 && v <= 30.0)) return refuse("voltage", v, "V", "0..30 V");
    std::lock_guard lock(plant_.mutex);
    plant_.motor_v_set = v;
    return Outcome::success();
  }
  Outcome set_current_limit(double a) override {
    if (!(a > 0.0 && a <= 3.0)) return refuse("current limit", a, "A", "0 < I <= 3 A");
    std::lock_guard lock(plant_.mutex);
    plant_.motor_i_limit = a;
    return Outcome::success();
  }
  Outcome set_output(bool on) override {
    std::lock_guard lock(plant_.mutex);
    plant_.motor_on = on;
    return Outcome::success();
  }
  Outcome measure(hal::MotorReadback& out) override {
    std::lock_guard lock(plant_.mutex);
    const double v = plant_.applied_motor_v();
    out = {v, v / plant_.p.motor_resistance_ohm, plant_.motor_on};
    return Outcome::success();
  }

 private:
  Outcome refuse(std::string_view what, double value, std::string_view unit, std::string_view range) const {
    std::ostringstream os;
    os << name() << " at " << endpoint() << ": " << what << ' ' << value << ' ' << unit << " is outside "
       << range;
    return Outcome::failure(Status::out_of_range, os.str());
  }

  Plant& plant_;
};

class VirtualEncoder final : public hal::AngleSensor {
 public:
  explicit VirtualEncoder(Plant& plant) : plant_(plant) {}
  std::string name() const override { return "virtual angle encoder (surrogate)"; }
  std::string endpoint() const override { return "inproc://surrogate/encoder"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override { return Outcome::success(); }
  ReadResult read(std::span<Sample> out) override { return plant_.drain(plant_.angle_out, out); }
  double nominal_rate_hz() const override { return plant_.p.encoder_rate_hz; }
  double resolution_rad() const override { return two_pi / plant_.p.encoder_counts_per_rev; }

 private:
  Plant& plant_;
};

class VirtualLaser final : public hal::DisplacementSensor {
 public:
  explicit VirtualLaser(Plant& plant) : plant_(plant) {}
  std::string name() const override { return "virtual optoNCDT laser (surrogate)"; }
  std::string endpoint() const override { return "inproc://surrogate/laser"; }
  Outcome init() override { return Outcome::success(); }
  Outcome safe_off() override { return Outcome::success(); }
  ReadResult read(std::span<Sample> out) override { return plant_.drain(plant_.dz_out, out); }
  double nominal_rate_hz() const override { return plant_.p.laser_rate_hz; }
  double resolution_m() const override { return plant_.p.laser_range_m / std::pow(2.0, plant_.p.laser_bits); }

 private:
  Plant& plant_;
};

class SurrogateRig final : public hal::Rig {
 public:
  SurrogateRig(const Scene& scene)
      : plant_(surrogate_params_from(scene), scene.seed),
        clock_([this](double t) { plant_.advance_to(t); }, scene.pace),
        shaker_(plant_), motor_(plant_), encoder_(plant_), laser_(plant_),
        description_("surrogate rig, scene '" + scene.name + "', material " + scene.material.name) {}

  std::string description() const override { return description_; }
  hal::Clock& clock() override { return clock_; }
  hal::ShakerDrive& shaker() override { return shaker_; }
  hal::MotorSupply& motor() override { return motor_; }
  hal::AngleSensor& angle() override { return encoder_; }
  hal::DisplacementSensor& displacement() override { return laser_; }

 private:
  Plant plant_;
  hal::SimulationClock clock_;
  VirtualShaker shaker_;
  VirtualMotor motor_;
  VirtualEncoder encoder_;
  VirtualLaser laser_;
  std::string description_;
};

}  // namespace

std::unique_ptr<hal::Rig> make_surrogate_rig(const Scene& scene) {
  // The surrogate's own tables: a key in them that nothing reads is a typo, refused with its file.
  static constexpr std::array<std::string_view, 4> kTables = {"surrogate", "effects", "shaker", "sensors"};
  dem::SceneKeyRecorder keys;
  auto rig = std::make_unique<SurrogateRig>(scene);
  try {
    keys.refuse_unread(scene.table, kTables);
  } catch (const std::invalid_argument& e) {
    throw SceneError(scene.path.string() + ": " + e.what());
  }
  return rig;
}

}  // namespace rheovane::sim
