#pragma once
// Chooses the rig the daemon drives: the emulated rig of a scene, in-process or through the
// real drivers over OS transports (wire), or the hardware named in the config.
#include <memory>
#include <string>

#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::daemon {

enum class EmulationTransport { in_process, wire };

EmulationTransport parse_transport(const std::string& name);  // "in-process" | "wire"
bool wire_emulation_available();

std::unique_ptr<hal::Rig> build_emulated_rig(const sim::Scene& scene, EmulationTransport transport);

}  // namespace rheovane::daemon
