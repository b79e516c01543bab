#include "rheovane/sim/rig_factory.hpp"

#include "rheovane/sim/surrogate_rig.hpp"
#ifdef RHEOVANE_HAVE_DEM
#include "rheovane/dem/dem_rig.hpp"
#endif

namespace rheovane::sim {

const std::vector<ModelEntry>& registered_models() {
  static const std::vector<ModelEntry> models = {
      {"surrogate", "closed-form phenomenology of the seed (omega(f), Delta Z lines); microseconds per sample",
       [](const Scene& s) { return make_surrogate_rig(s); }},
#ifdef RHEOVANE_HAVE_DEM
      {"dem", "discrete-element model of the grains (linear spring-dashpot with tangential history)",
       [](const Scene& s) { return rheovane::dem::make_dem_rig(s.table, s.seed, s.pace); }},
#endif
  };
  return models;
}

std::unique_ptr<hal::Rig> make_virtual_rig(const Scene& scene) {
  std::string known;
  for (const auto& m : registered_models()) {
    if (scene.model == m.name) return m.create(scene);
    known += (known.empty() ? "" : ", ") + std::string(m.name);
  }
  throw SceneError(scene.path.string() + ": unknown model '" + scene.model + "' in [scene]; known models: " + known);
}

}  // namespace rheovane::sim
