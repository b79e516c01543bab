#pragma once
// The instrument interfaces the daemon drives. One class per instrument implements one of
// these (a wire-protocol driver, or a virtual instrument of the emulated rig). Lifecycle:
// init() once, configure() with settings, then set/read calls; safe_off() always tries to
// leave the hardware safe (shaker off, motor off) and reports what it could not do. Every
// call returns an Outcome whose message, on failure, is the driver's full account (the
// instrument, its endpoint, what was asked, what the device said); callers pass it on as is.
#include <span>
#include <string>

#include "rheovane/hal/sample.hpp"
#include "rheovane/hal/status.hpp"

namespace rheovane::hal {

class Instrument {
 public:
  virtual ~Instrument() = default;
  [[nodiscard]] virtual std::string name() const = 0;      // e.g. "shaker (Keysight 33500B)"
  [[nodiscard]] virtual std::string endpoint() const = 0;  // e.g. "tcp://127.0.0.1:5025"
  virtual Outcome init() = 0;
  virtual Outcome safe_off() = 0;
};

struct ShakerReadback {
  double frequency_hz = 0.0;
  double amplitude_m = 0.0;  // displacement amplitude of the plate, z = A sin(2 pi f t)
  bool output_on = false;
};

// Signal generator + amplifier + shaker, seen as one sine displacement source.
class ShakerDrive : public Instrument {
 public:
  virtual Outcome set_sine(double frequency_hz, double amplitude_m) = 0;
  virtual Outcome off() = 0;
  virtual Outcome readback(ShakerReadback& out) = 0;
};

struct MotorReadback {
  double voltage_v = 0.0;
  double current_a = 0.0;
  bool output_on = false;
};

// The dc supply of the vane's motor.
class MotorSupply : public Instrument {
 public:
  virtual Outcome set_voltage(double volts) = 0;
  virtual Outcome set_current_limit(double amps) = 0;
  virtual Outcome set_output(bool on) = 0;
  virtual Outcome measure(MotorReadback& out) = 0;
};

// A stream of timestamped samples. read() drains what has arrived since the last call into
// the caller's buffer and never blocks longer than the driver's deadline.
class SampleStream : public Instrument {
 public:
  virtual ReadResult read(std::span<Sample> out) = 0;
  [[nodiscard]] virtual double nominal_rate_hz() const = 0;
};

// Vane angle, radians, unwrapped or wrapped as the device reports (resolution says the step).
class AngleSensor : public SampleStream {
 public:
  [[nodiscard]] virtual double resolution_rad() const = 0;
};

// Top-plate height Delta Z, metres.
class DisplacementSensor : public SampleStream {
 public:
  [[nodiscard]] virtual double resolution_m() const = 0;
};

// The set of instruments a run uses, plus the clock their samples are stamped with.

}  // namespace rheovane::hal
