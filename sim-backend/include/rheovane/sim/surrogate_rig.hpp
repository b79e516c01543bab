#pragma once
// The virtual rig served by the surrogate model, in-process: four virtual instruments behind
// the HAL interfaces and a simulation clock that generates samples as time advances.
#include <memory>

#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"
#include "rheovane/sim/surrogate_model.hpp"

namespace rheovane::sim {

std::unique_ptr<hal::Rig> make_surrogate_rig(const Scene& scene);

}  // namespace rheovane::sim
