#pragma once
// The real rig: the four drivers built from the config's [rig] section (one table per
// instrument: [rig.shaker], [rig.supply], [rig.laser], [rig.encoder]), as one hal::Rig whose
// clock is the monotonic clock that stamps every sample on receipt. Wire emulation builds
// the same rig, pointed at the virtual instruments.
#include <memory>
#include <string>

#include <toml++/toml.h>

#include "rheovane/drivers/can_encoder.hpp"
#include "rheovane/drivers/dc_supply.hpp"
#include "rheovane/drivers/function_generator.hpp"
#include "rheovane/drivers/optoncdt_laser.hpp"
#include "rheovane/hal/rig.hpp"

namespace rheovane::drivers {

struct HardwareRigConfig {
  std::string description = "lab rig";
  std::string shaker_address;  // tcp://HOST:5025, usbtmc://0957:2807[/SERIAL], serial:///dev/ttyS0@9600
  FunctionGeneratorConfig shaker;
  std::string supply_address;
  DcSupplyConfig supply;
  std::string laser_device;  // /dev/ttyUSB0
  int laser_baud = 115200;
  OptoNcdtConfig laser;
  std::string encoder_address;  // can://can0, canudp://127.0.0.1:PORT
  CanEncoderConfig encoder;
};

// Reads [rig]; throws std::invalid_argument naming the file, the key and what was expected
// (unknown keys included, so a typo is not silently ignored).
HardwareRigConfig parse_rig_config(const toml::table& rig, const std::string& where);

// An SCPI link for an address: tcp://, usbtmc://VID:PID[/SERIAL], serial://PATH@BAUD.
std::unique_ptr<ScpiLink> make_scpi_link(const std::string& address);

// Builds the drivers and runs init() on each; throws std::runtime_error with the failing
// instrument's message (after making the others safe).
std::unique_ptr<hal::Rig> make_hardware_rig(const HardwareRigConfig& config);

}  // namespace rheovane::drivers
