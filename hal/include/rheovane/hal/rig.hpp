#pragma once
// A rig: the four instruments and the clock that stamps their samples. The daemon holds one;
// it is served by real drivers or by the virtual rig.
#include <memory>
#include <string>

#include "rheovane/hal/clock.hpp"
#include "rheovane/hal/instruments.hpp"

namespace rheovane::hal {

class Rig {
 public:
  virtual ~Rig() = default;
  [[nodiscard]] virtual std::string description() const = 0;
  virtual Clock& clock() = 0;
  virtual ShakerDrive& shaker() = 0;
  virtual MotorSupply& motor() = 0;
  virtual AngleSensor& angle() = 0;
  virtual DisplacementSensor& displacement() = 0;

  // Best effort on every instrument; the message lists whatever failed.
  Outcome safe_off_all() {
    std::string failures;
    for (Instrument* i : {static_cast<Instrument*>(&shaker()), static_cast<Instrument*>(&motor())}) {
      Outcome o = i->safe_off();
      if (!o.ok()) failures += i->name() + ": " + o.message + "; ";
    }
    return failures.empty() ? Outcome::success() : Outcome::failure(Status::error, failures);
  }
};

}  // namespace rheovane::hal
