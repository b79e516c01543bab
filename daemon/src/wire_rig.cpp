#include "rheovane/daemon/wire_rig.hpp"

#include <stdexcept>

#include "rheovane/drivers/can_encoder.hpp"
#include "rheovane/drivers/dc_supply.hpp"
#include "rheovane/drivers/function_generator.hpp"
#include "rheovane/drivers/optoncdt_laser.hpp"
#include "rheovane/drivers/serial_stream.hpp"
#include "rheovane/drivers/tcp_stream.hpp"
#include "rheovane/sim/instruments/virtual_instrument_set.hpp"
#include "rheovane/sim/rig_factory.hpp"

namespace rheovane::daemon {

namespace {

namespace vi = sim::instruments;

class WireRig final : public hal::Rig {
 public:
  explicit WireRig(const sim::Scene& scene) : set_(scene, sim::make_virtual_rig(scene)) {
    set_.start();
    const vi::WireSettings& w = set_.settings();
    auto ep = set_.endpoints();

    drivers::FunctionGeneratorConfig fc;
    std::vector<drivers::CalibrationPoint> cal;
    for (const auto& g : w.shaker_gain) cal.push_back({g.frequency_hz, g.mm_per_vpp});
    fc.calibration = drivers::CalibrationTable(cal);
    shaker_ = std::make_unique<drivers::FunctionGenerator>(
        fc, std::make_unique<drivers::LineLink>(drivers::make_tcp_stream(ep.at("shaker"))));

    motor_ = std::make_unique<drivers::DcSupply>(
        drivers::DcSupplyConfig{}, std::make_unique<drivers::LineLink>(drivers::make_tcp_stream(ep.at("supply"))));

    drivers::OptoNcdtConfig lc;
    lc.measuring_range_mm = w.laser_range_mm;
    lc.reference_mm = w.laser_reference_mm;
    lc.sign = w.laser_sign;
    lc.scan_rate_hz = w.laser_scan_rate_hz;
    laser_ = std::make_unique<drivers::OptoNcdtLaser>(
        lc, std::make_unique<drivers::SerialStream>(set_.laser().device_path(), 115200), clock_);

    drivers::CanEncoderConfig ec;
    ec.node = w.encoder_node;
    encoder_ = std::make_unique<drivers::CanEncoder>(ec, drivers::make_can_transport(ep.at("encoder")), clock_);

    for (hal::Instrument* i : {static_cast<hal::Instrument*>(shaker_.get()), static_cast<hal::Instrument*>(motor_.get()),
                               static_cast<hal::Instrument*>(laser_.get()), static_cast<hal::Instrument*>(encoder_.get())}) {
      hal::Outcome o = i->init();
      if (!o.ok()) throw std::runtime_error("wire emulation: " + o.message);
    }
    description_ = "wire emulation of " + set_.host().description() + " (shaker " + ep.at("shaker") + ", supply " +
                   ep.at("supply") + ", laser " + ep.at("laser") + ", encoder " + ep.at("encoder") + ")";
  }

  ~WireRig() override {
    (void)safe_off_all();
    (void)laser_->safe_off();
    (void)encoder_->safe_off();
    // Drivers go before the virtual instruments they talk to (members are destroyed in reverse).
    encoder_.reset();
    laser_.reset();
    motor_.reset();
    shaker_.reset();
    set_.stop();
  }

  [[nodiscard]] std::string description() const override { return description_; }
  hal::Clock& clock() override { return clock_; }
  hal::ShakerDrive& shaker() override { return *shaker_; }
  hal::MotorSupply& motor() override { return *motor_; }
  hal::AngleSensor& angle() override { return *encoder_; }
  hal::DisplacementSensor& displacement() override { return *laser_; }

 private:
  vi::VirtualInstrumentSet set_;
  hal::MonotonicClock clock_;  // stamps every sample on receipt; see docs/DRIVERS.md
  std::unique_ptr<drivers::FunctionGenerator> shaker_;
  std::unique_ptr<drivers::DcSupply> motor_;
  std::unique_ptr<drivers::OptoNcdtLaser> laser_;
  std::unique_ptr<drivers::CanEncoder> encoder_;
  std::string description_;
};

}  // namespace

std::unique_ptr<hal::Rig> make_wire_emulated_rig(const sim::Scene& scene) { return std::make_unique<WireRig>(scene); }

}  // namespace rheovane::daemon
