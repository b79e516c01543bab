#pragma once
// Exports a seed-box system as a LAMMPS data file (atom_style sphere), so LAMMPS runs the very same
// initial state in the benchmark: type 1 free grains, 2 bottom plate, 3 probe, 4 top plate.
#include <string>

#include "rheovane/dem/scene_builder.hpp"

namespace rheovane::dem::tools {

void write_lammps_data(const std::string& path, const DemScene& scene);

}  // namespace rheovane::dem::tools
