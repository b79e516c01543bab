#include "rheovane/daemon/rig_builder.hpp"

#include <stdexcept>

#include "rheovane/sim/rig_factory.hpp"
#ifdef RHEOVANE_HAVE_WIRE_EMULATION
#include "rheovane/daemon/wire_rig.hpp"
#endif

namespace rheovane::daemon {

EmulationTransport parse_transport(const std::string& name) {
  if (name == "in-process") return EmulationTransport::in_process;
  if (name == "wire") return EmulationTransport::wire;
  throw std::invalid_argument("unknown transport '" + name + "': use in-process or wire");
}

bool wire_emulation_available() {
#ifdef RHEOVANE_HAVE_WIRE_EMULATION
  return true;
#else
  return false;
#endif
}

std::unique_ptr<hal::Rig> build_emulated_rig(const sim::Scene& scene, EmulationTransport transport) {
  if (transport == EmulationTransport::wire) {
#ifdef RHEOVANE_HAVE_WIRE_EMULATION
    return make_wire_emulated_rig(scene);  // WIRE-EMULATION HOOK
#else
    throw std::runtime_error("this build has no virtual instruments: use --transport in-process");
#endif
  }
  return sim::make_virtual_rig(scene);
}

}  // namespace rheovane::daemon
