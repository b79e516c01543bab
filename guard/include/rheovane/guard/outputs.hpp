#pragma once
// The two outputs that can hurt someone when nobody watches the rig: the shaker's generator
// output and the motor supply's output. The dead-man guard (rheovane-guard) and rheovaned at
// its start switch them off with the real drivers, from the config's [rig] section, without
// touching the sensors.
#include <chrono>
#include <filesystem>
#include <optional>
#include <string>

#include "rheovane/drivers/hardware_rig.hpp"

namespace rheovane::guard {

// Reads [rig.shaker] and [rig.supply] of the config file. The other [rig] tables are not needed
// to switch the outputs off, so a mistake in them (a laser typo) does not stop it. nullopt when
// the file has no [rig]; throws std::invalid_argument naming the file and key otherwise.
std::optional<drivers::HardwareRigConfig> load_outputs_config(const std::filesystem::path& config);

// What happened to one output.
struct OutputReport {
  std::string instrument;  // the driver's name
  std::string endpoint;
  bool off = false;        // switched off and confirmed by readback
  int attempts = 0;
  std::string detail;      // the driver's message when it could not confirm
};

struct OffReport {
  OutputReport shaker, supply;
  double elapsed_s = 0.0;  // from the call to both outputs confirmed (or given up)
  [[nodiscard]] bool all_off() const { return shaker.off && supply.off; }
  // One line for a log: what is off, what is not and what to do then.
  [[nodiscard]] std::string summary() const;
};

// Connects to both instruments with the drivers (both at once), switches their outputs off and
// confirms by readback (OUTP? 0, OUTP? OFF). An instrument that does not answer is tried again
// until `give_up_after` has passed.
OffReport switch_outputs_off(const drivers::HardwareRigConfig& rig, std::chrono::milliseconds give_up_after);

}  // namespace rheovane::guard
