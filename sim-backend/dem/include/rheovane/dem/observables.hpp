#pragma once
// Time series of a scene's observables, sampled from a running system: probe x and v_x, vane theta and
// omega, top plate z, coordination number, E_tra and E_rot per grain, the energy ledger (injected,
// dissipated at the bottom and in the bulk, residual) and the largest overlap. Rates (energy per unit
// time) are differences of the cumulative columns over the sample interval.
#include <string>
#include <vector>

#include "rheovane/dem/scene_builder.hpp"

namespace rheovane::dem {

struct Column {
  std::string name;
  std::string unit;  // reduced units: d, m, t0
  std::vector<double> values;
};

class Recorder {
 public:
  explicit Recorder(const DemScene& scene);
  void sample(const DemScene& scene);
  const std::vector<Column>& columns() const { return columns_; }
  std::size_t rows() const { return columns_.empty() ? 0 : columns_[0].values.size(); }
  const Column* find(const std::string& name) const;
  // d(column)/dt between consecutive samples (first entry 0): e.g. the injected power.
  std::vector<double> rate(const std::string& name) const;

 private:
  Column& col(const std::string& name, const std::string& unit);
  std::vector<Column> columns_;
  std::vector<std::string> on_;
};

}  // namespace rheovane::dem
