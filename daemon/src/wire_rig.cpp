#include "rheovane/daemon/wire_rig.hpp"

#include <stdexcept>

#include "rheovane/drivers/hardware_rig.hpp"
#include "rheovane/sim/instruments/virtual_instrument_set.hpp"
#include "rheovane/sim/rig_factory.hpp"

namespace rheovane::daemon {

namespace {

namespace vi = sim::instruments;

// The lab rig's configuration, pointed at the virtual instruments' endpoints and using the
// same numbers (calibration, laser range, encoder node) as the emulated hardware.
drivers::HardwareRigConfig wire_config(vi::VirtualInstrumentSet& set, const drivers::CalibrationTable* driving) {
  const vi::WireSettings& w = set.settings();
  auto ep = set.endpoints();
  drivers::HardwareRigConfig c;
  c.description = "wire emulation of " + set.host().description();
  c.shaker_address = ep.at("shaker");
  std::vector<drivers::CalibrationPoint> cal;
  for (const auto& g : w.shaker_gain) cal.push_back({g.frequency_hz, g.mm_per_vpp});
  c.shaker.calibration = driving ? *driving : drivers::CalibrationTable(cal);
  c.supply_address = ep.at("supply");
  c.laser_device = set.laser().device_path();
  c.laser.measuring_range_mm = w.laser_range_mm;
  c.laser.reference_mm = w.laser_reference_mm;
  c.laser.sign = w.laser_sign;
  c.laser.scan_rate_hz = w.laser_scan_rate_hz;
  c.encoder_address = ep.at("encoder");
  c.encoder.node = w.encoder_node;
  return c;
}

class WireRig final : public hal::Rig {
 public:
  WireRig(const sim::Scene& scene, const drivers::CalibrationTable* driving) : set_(scene, sim::make_virtual_rig(scene)) {
    set_.start();
    try {
      rig_ = drivers::make_hardware_rig(wire_config(set_, driving));
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("wire emulation: ") + e.what());
    }
  }
  ~WireRig() override {
    rig_.reset();  // the drivers go (and make everything safe) before their virtual instruments
    set_.stop();
  }

  [[nodiscard]] std::string description() const override { return rig_->description(); }
  // The drivers' monotonic clock: it stamps every sample on receipt (docs/DRIVERS.md, "Clock").
  hal::Clock& clock() override { return rig_->clock(); }
  hal::ShakerDrive& shaker() override { return rig_->shaker(); }
  hal::MotorSupply& motor() override { return rig_->motor(); }
  hal::AngleSensor& angle() override { return rig_->angle(); }
  hal::DisplacementSensor& displacement() override { return rig_->displacement(); }

 private:
  vi::VirtualInstrumentSet set_;
  std::unique_ptr<hal::Rig> rig_;
};

}  // namespace

std::unique_ptr<hal::Rig> make_wire_emulated_rig(const sim::Scene& scene, const drivers::CalibrationTable* driving) {
  return std::make_unique<WireRig>(scene, driving);
}

ShakerCalibrationSetup wire_calibration_setup(const sim::Scene& scene, const std::filesystem::path& calibration_file) {
  ShakerCalibrationSetup s;
  s.file = calibration_file;
  if (!calibration_file.empty() && std::filesystem::exists(calibration_file)) {
    const drivers::CalibrationFile f = drivers::read_calibration_file(calibration_file);
    s.driving = f.table;
    s.origin = "measured " + f.date + ", " + calibration_file.string();
    return s;
  }
  std::vector<drivers::CalibrationPoint> cal;
  for (const auto& g : vi::parse_wire_settings(scene).shaker_gain) cal.push_back({g.frequency_hz, g.mm_per_vpp});
  s.driving = drivers::CalibrationTable(cal);
  s.origin = "typed in: " + scene.path.string() + " [wire] shaker_gain";
  return s;
}

}  // namespace rheovane::daemon
