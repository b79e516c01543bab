#pragma once
// Wire emulation: the scene's virtual instruments on real OS transports, and the real drivers
// connected to them, as one hal::Rig. Every setpoint and sample crosses the same bytes as on
// hardware (SCPI over TCP, ILD1402 frames over a pty, CANopen over the CAN stand-in).
// Samples are stamped on receipt by the drivers with the rig's monotonic clock (see
// docs/DRIVERS.md, "Clock"); clock() returns that clock.
#include <filesystem>
#include <memory>

#include "rheovane/daemon/calibration.hpp"
#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::daemon {

// Starts the virtual instruments, connects and initialises the drivers; throws
// std::runtime_error naming the instrument that failed. The rig owns the virtual instruments.
// `driving`: the mm-per-Vpp table the generator's driver uses; nullptr: the scene's [wire] shaker_gain.
std::unique_ptr<hal::Rig> make_wire_emulated_rig(const sim::Scene& scene, const drivers::CalibrationTable* driving = nullptr);
// The table the drivers use on this scene and where a calibration writes: the measured one at
// `calibration_file` when that exists, else the scene's [wire] shaker_gain (typed in by hand, as
// on a lab PC before its first calibration).
ShakerCalibrationSetup wire_calibration_setup(const sim::Scene& scene, const std::filesystem::path& calibration_file);

}  // namespace rheovane::daemon
