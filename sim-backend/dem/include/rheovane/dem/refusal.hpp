#pragma once
// The one error a DEM run raises when it cannot go on safely: an unstable timestep at set-up, or a
// watchdog (NaN, overlap, too fast for the neighbour skin) during a run. The message names the
// contact type or grain, the step, and what to change.
#include <stdexcept>
#include <string>

namespace rheovane::dem {

class DemRefusal : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace rheovane::dem
