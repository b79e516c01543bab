#pragma once
// Chooses the rig the daemon drives: the emulated rig of a scene, in-process or through the
// real drivers over OS transports (wire), or the hardware named in the config.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "rheovane/drivers/calibration_table.hpp"
#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::daemon {

struct ShakerCalibrationSetup;  // calibration.hpp

enum class EmulationTransport { in_process, wire };

EmulationTransport parse_transport(const std::string& name);  // "in-process" | "wire"
bool wire_emulation_available();

// `driving` (wire only): the generator driver's mm-per-Vpp table; nullptr: the scene's own.
std::unique_ptr<hal::Rig> build_emulated_rig(const sim::Scene& scene, EmulationTransport transport,
                                             const drivers::CalibrationTable* driving = nullptr);
// The transport a scene asks for ([scene] transport = "in-process" | "wire"; default in-process).
EmulationTransport scene_transport(const sim::Scene& scene);
// The lab rig from the config file's [rig] section (docs/DRIVERS.md); nullptr when it has none.
std::unique_ptr<hal::Rig> build_hardware_rig(const std::filesystem::path& config_path);
// The lab rig's shaker table for calibration.start: the file [rig.shaker] calibration_file names
// (a calibration writes it, the driver reads it at its next start) and the table driving now.
// nullopt when the config names no such file: a measured table would have nowhere to be read from.
std::optional<ShakerCalibrationSetup> hardware_calibration_setup(const std::filesystem::path& config_path);

}  // namespace rheovane::daemon
