#pragma once
// Builds the virtual rig a scene asks for. Models register in one table (rig_factory.cpp),
// one row each, so a new backend is added by data, not by an if-chain.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rheovane/hal/rig.hpp"
#include "rheovane/sim/scene.hpp"

namespace rheovane::sim {

using RigCreator = std::function<std::unique_ptr<hal::Rig>(const Scene&)>;

struct ModelEntry {
  const char* name;
  const char* summary;
  RigCreator create;
};

const std::vector<ModelEntry>& registered_models();

// Throws SceneError when the scene's model is unknown (the message lists the known ones).
std::unique_ptr<hal::Rig> make_virtual_rig(const Scene& scene);

}  // namespace rheovane::sim
