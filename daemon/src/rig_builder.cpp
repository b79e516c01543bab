#include "rheovane/daemon/rig_builder.hpp"

#include "rheovane/daemon/calibration.hpp"

#include <stdexcept>

#include <toml++/toml.h>

#include "rheovane/drivers/hardware_rig.hpp"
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

std::unique_ptr<hal::Rig> build_emulated_rig(const sim::Scene& scene, EmulationTransport transport,
                                             const drivers::CalibrationTable* driving) {
  if (transport == EmulationTransport::wire) {
#ifdef RHEOVANE_HAVE_WIRE_EMULATION
    return make_wire_emulated_rig(scene, driving);  // WIRE-EMULATION HOOK
#else
    (void)driving;
    throw std::runtime_error("this build has no virtual instruments: use --transport in-process");
#endif
  }
  return sim::make_virtual_rig(scene);
}

EmulationTransport scene_transport(const sim::Scene& scene) {
  const auto name = scene.table["scene"]["transport"].value<std::string>();
  if (!name) return EmulationTransport::in_process;
  try {
    return parse_transport(*name);
  } catch (const std::invalid_argument& e) {
    throw sim::SceneError(scene.path.string() + ": [scene] transport: " + e.what());
  }
}

namespace {

// The config's [rig] section as the drivers read it; nullopt when there is none.
std::optional<drivers::HardwareRigConfig> read_rig_config(const std::filesystem::path& config_path) {
  toml::table table;
  try {
    table = toml::parse_file(config_path.string());
  } catch (const toml::parse_error& e) {
    throw std::runtime_error(config_path.string() + ": not valid TOML: " + std::string(e.description()));
  }
  const toml::table* rig = table["rig"].as_table();
  if (!rig) return std::nullopt;
  return drivers::parse_rig_config(*rig, config_path.string() + " [rig]");
}

}  // namespace

std::unique_ptr<hal::Rig> build_hardware_rig(const std::filesystem::path& config_path) {
  const std::optional<drivers::HardwareRigConfig> c = read_rig_config(config_path);
  return c ? drivers::make_hardware_rig(*c) : nullptr;
}

std::optional<ShakerCalibrationSetup> hardware_calibration_setup(const std::filesystem::path& config_path) {
  const std::optional<drivers::HardwareRigConfig> c = read_rig_config(config_path);
  if (!c || c->shaker.calibration_file.empty()) return std::nullopt;
  ShakerCalibrationSetup s;
  s.file = c->shaker.calibration_file;
  s.driving = c->shaker.calibration;  // the file's table when it exists (the driver's choice), else the typed rows
  s.origin = std::filesystem::exists(s.file)
                 ? "measured " + drivers::read_calibration_file(s.file).date + ", " + s.file.string()
                 : "typed in: " + config_path.string() + " [rig.shaker] calibration";
  return s;
}

}  // namespace rheovane::daemon
