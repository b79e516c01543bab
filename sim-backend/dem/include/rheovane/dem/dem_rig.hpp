#pragma once
// The virtual rig served by the DEM: a hal::Rig whose simulation clock advances the DEM (reduced
// units converted to SI here, once), whose shaker sets the container vibration, whose motor voltage
// sets the vane torque (tau = torque_at_3v * V / 3), and whose angle and displacement sensors yield
// the vane theta(t) and the top plate Delta Z(t) at fixed simulation-time rates.
#include <cstdint>
#include <memory>

#include <toml++/toml.h>

#include "rheovane/hal/rig.hpp"

namespace rheovane::dem {

// Builds and settles the scene's system (geometry "rig" or "seed_box"; for the box the "vane angle" is
// the probe's x over its lever arm of 1 d and Delta Z the top plate). Throws DemRefusal or
// std::invalid_argument with the reason when the scene cannot run.
std::unique_ptr<rheovane::hal::Rig> make_dem_rig(const toml::table& scene, std::uint64_t seed, double pace);

}  // namespace rheovane::dem
