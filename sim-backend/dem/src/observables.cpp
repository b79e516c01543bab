#include "rheovane/dem/observables.hpp"

#include <algorithm>

namespace rheovane::dem {

Recorder::Recorder(const DemScene& scene) : on_(scene.observables) {}

Column& Recorder::col(const std::string& name, const std::string& unit) {
  for (Column& c : columns_) if (c.name == name) return c;
  columns_.push_back({name, unit, {}});
  return columns_.back();
}

const Column* Recorder::find(const std::string& name) const {
  for (const Column& c : columns_) if (c.name == name) return &c;
  return nullptr;
}

std::vector<double> Recorder::rate(const std::string& name) const {
  const Column* c = find(name);
  const Column* t = find("time");
  std::vector<double> r;
  if (!c || !t) return r;
  r.assign(c->values.size(), 0.0);
  for (std::size_t k = 1; k < c->values.size(); ++k) {
    const double dt = t->values[k] - t->values[k - 1];
    r[k] = dt > 0.0 ? (c->values[k] - c->values[k - 1]) / dt : 0.0;
  }
  return r;
}

void Recorder::sample(const DemScene& scene) {
  const System& sys = *scene.system;
  auto on = [&](const char* n) { return std::find(on_.begin(), on_.end(), n) != on_.end(); };
  col("time", "t0").values.push_back(sys.time());
  col("drive_z", "d").values.push_back(sys.drive().z(sys.time()));
  if (on("probe") && scene.probe >= 0) {
    col("probe_x", "d").values.push_back(sys.body(scene.probe).ref.x);
    col("probe_vx", "d/t0").values.push_back(sys.body(scene.probe).vel.x);
  }
  if (on("vane") && scene.vane >= 0) {
    col("vane_theta", "rad").values.push_back(sys.body(scene.vane).angle);
    col("vane_omega", "rad/t0").values.push_back(sys.body(scene.vane).omega);
  }
  if (on("top_plate") && scene.top >= 0) {
    col("top_z", "d").values.push_back(sys.body(scene.top).ref.z);
    col("top_vz", "d/t0").values.push_back(sys.body(scene.top).vel.z);
  }
  const bool need_snapshot = on("coordination") || on("energies") || on("dissipation") || on("ledger") || on("overlap");
  if (!need_snapshot) return;
  // Only the walks these observables need: the ledger's counters and the overlap come for free.
  const unsigned parts = (on("coordination") ? SnapshotParts::contacts : 0u) |
                         (on("energies") ? SnapshotParts::kinetic : 0u) | (on("ledger") ? SnapshotParts::energy : 0u);
  const Snapshot s = sys.snapshot(parts);
  if (on("coordination")) col("coordination", "1").values.push_back(s.coordination);
  if (on("energies")) {
    col("e_tra_per_grain", "m d^2/t0^2").values.push_back(s.e_tra_per_grain);
    col("e_rot_per_grain", "m d^2/t0^2").values.push_back(s.e_rot_per_grain);
  }
  if (on("dissipation") || on("ledger")) {
    col("injected", "m d^2/t0^2").values.push_back(s.ledger.injected);
    col("dissipated_bottom", "m d^2/t0^2").values.push_back(s.ledger.dissipated_boundary);
    col("dissipated_bulk", "m d^2/t0^2").values.push_back(s.ledger.dissipated_bulk);
  }
  if (on("ledger")) {
    col("energy", "m d^2/t0^2").values.push_back(s.ledger.energy);
    col("ledger_residual", "m d^2/t0^2").values.push_back(s.ledger.residual());
  }
  if (on("overlap")) col("max_overlap", "d").values.push_back(s.max_overlap);
}

}  // namespace rheovane::dem
