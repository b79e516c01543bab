#pragma once
// Builds a DEM system from a scene table: the seed's periodic box (reduced units, probe pulled by F)
// or the rig (SI inputs converted once: cylinder, conical floor, 218 g top plate, motor-driven vane).
// Which effects are on, which observables are recorded, and the run length come from the scene too.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "rheovane/dem/system.hpp"
#include "rheovane/dem/units.hpp"

namespace rheovane::dem {

struct DemScene {
  std::string name;
  std::string geometry;  // "seed_box" or "rig"
  std::unique_ptr<System> system;
  Units units;            // reduced <-> SI (identity for the seed's box)
  int probe = -1, top = -1, vane = -1, plate = -1;  // body indices, -1 when absent
  double run_time = 10.0;      // t0, from [run] time (or steps * dt)
  double settle_time = 0.0;    // t0 with the drive off before recording
  double sample_every = 0.05;  // t0 between observable samples
  double drive_amplitude = 0.0, drive_frequency = 0.0;  // reduced, applied after settling
  double torque_per_volt = 0.0;  // reduced torque per motor volt (rig)
  // Rig: the top plate is held until half the settling, then lowered to top_clearance above the
  // highest grain (or top_above, the vane's top, if higher) and released.
  bool top_lowered_on_settling = false;
  double top_clearance = 0.0, top_above = 0.0;
  std::vector<std::string> observables;
  std::vector<std::string> notes;  // what was chosen (dt, kn, counts), for logs and HDF5 attributes
};

// `threads` > 0 overrides [dem] threads. Throws DemRefusal (unstable dt, impossible geometry) or
// std::invalid_argument (bad keys) with a message naming the key.
DemScene build_dem_scene(const toml::table& scene, std::uint64_t seed, int threads = 0);

// Settles (drive off) for settle_time (the rig's top plate lowered onto the grains half way), then
// applies the scene's drive. Idempotent per scene.
void settle_and_start_drive(DemScene& s);

// The known observable names, for validation and for the tool's help.
const std::vector<std::string>& known_observables();

}  // namespace rheovane::dem
