#pragma once
// Wire emulation: the scene's virtual instruments on real OS transports, and the real drivers
// connected to them, as one hal::Rig. Every setpoint and sample crosses the same bytes as on
// hardware (SCPI over TCP, ILD1402 frames over a pty, CANopen over the CAN stand-in).
// Samples are stamped on receipt by the drivers with the rig's monotonic clock (see
// docs/DRIVERS.md, "Clock"); clock() returns that clock.
#include <memory>

#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::daemon {

// Starts the virtual instruments, connects and initialises the drivers; throws
// std::runtime_error naming the instrument that failed. The rig owns the virtual instruments.
std::unique_ptr<hal::Rig> make_wire_emulated_rig(const sim::Scene& scene);

}  // namespace rheovane::daemon
